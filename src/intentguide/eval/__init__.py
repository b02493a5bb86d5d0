"""Evaluations of the stages against the paper's tables (one module per table)."""
