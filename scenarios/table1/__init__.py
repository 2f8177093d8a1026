"""Table 1 experiments of the paper."""
