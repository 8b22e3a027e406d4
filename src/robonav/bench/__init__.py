"""Experiments: reproduce the paper's Section III tables side by side with ours."""
