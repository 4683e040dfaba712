"""The tables every result file and report shares: the one row type (rows), cells and their formats (cells), results
files (formats) and seed groups with their intervals (summary)."""
