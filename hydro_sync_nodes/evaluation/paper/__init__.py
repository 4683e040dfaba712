"""The paper comparison report: paper A's numbers (numbers, from paper_a.yaml), the report and its sections, and the
explanations of where the results differ from the paper."""
