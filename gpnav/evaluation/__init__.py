"""Closed-loop trials, their metrics and the ground-truth oracle."""
