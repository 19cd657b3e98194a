"""Metrics, plots and reports computed from runs and recordings."""
