"""Command line: argparse only; each command calls a library function and maps errors to exit codes."""
