"""Experiments: scenarios (TOML), single runs, the paper's comparisons, the demo."""
