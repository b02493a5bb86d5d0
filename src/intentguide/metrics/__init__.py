"""Trajectory metrics, reward and intent ranking (paper supplement, "Reward model",
"Reasoning model"; end-to-end section). Every metric is recomputable from a trajectory
JSON alone (`metrics_from_trajectory`). `trajectory`: a solution with its metrics in memory
(`MeasuredSolution`) and a solution (or a propagation) as the trajectory JSON, the one place
where arrays become the file. The strict lexicographic best (no tolerance, operator or
paper reading of observation) is the decision stage's `decision.select`."""

from .compute import (
    DELTA_R_OBS_M,
    REWARD_LAMBDA,
    SAMPLES_PER_STEP,
    compute_metrics,
    dense_ranges,
    metrics_from_trajectory,
    node_ranges,
    observation_reward,
    reward,
)
from .ranking import (
    METRIC_KEYS,
    TOLERANCES,
    beats,
    dual_win,
    lexicographic_best,
    single_win,
    win_flags,
    win_summary,
)

__all__ = [
    "DELTA_R_OBS_M", "METRIC_KEYS", "REWARD_LAMBDA", "SAMPLES_PER_STEP", "TOLERANCES",
    "beats", "compute_metrics", "dense_ranges", "dual_win", "lexicographic_best",
    "metrics_from_trajectory", "node_ranges", "observation_reward", "reward", "single_win",
    "win_flags", "win_summary",
]
