"""Experiment-versus-simulation comparison (issue: compare-accordion)."""

__all__: list[str] = []
