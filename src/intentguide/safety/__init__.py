"""Chance-constrained passive safety: covariance models and the drift-sample constraint."""
