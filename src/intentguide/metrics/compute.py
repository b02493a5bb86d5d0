"""Trajectory metrics (paper supplement, "Reward model" and "Reasoning model / dataset
generation"; docs/CONCEPTS.md, "Metrics, reward and lambda").

On nodes j = 0..N with pre-impulse states x_j and impulses u_j (j < N):
- fuel_mps = R_c = sum_j ||u_j||_2;  time_s = t_N - t_0 (= N dt).
- Node range rho_j = ||(Psi(t_j) x_j)[:3]||.
- observation = R_o = -(1/N) sum_{j=j1}^{j2} rho_j, with j1 / j2 the first / last node with
  rho_j <= r_koz + DELTA_R_OBS_M (the whole contiguous interval between them, including
  nodes that leave the region in between), 0 if no node enters; observation_steps =
  j2 - j1 + 1 (0 if none). As in the paper, a longer window makes R_o more negative.
- safety_margin_m = min range over the controlled trajectory minus r_koz (with a keep-out
  ellipsoid in force, the smallest distance beyond it along the ray from the chief,
  `ellipsoid_margins`). Between nodes
  the state drifts freely from the post-impulse state: x(t) = Phi(t, t_j)(x_j + Gamma(t_j)
  u_j), sampled at t_j + s (t_{j+1} - t_j) / S, s = 0..S-1 (S = samples_per_step >= 10 by
  default), plus the final node x_N. The paper's node-only min_j rho(x_j) is never smaller.
- reward = R = -lambda R_c + R_o (paper, "Reward model").
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..astro.elements import KeplerElements
from ..astro.stm import control_matrix, rtn_map, stm_j2
from ..errors import InputError
from ..scp.trajectory import Trajectory

DELTA_R_OBS_M = 50.0
"""Delta r [m]: the observation region is the sphere of radius r_koz + Delta r."""

REWARD_LAMBDA = 100.0
"""lambda [m per (m/s)] of R = -lambda R_c + R_o. The paper does not state its value. R_o is
minus a mean range in metres (tens of metres) while R_c is a delta-v of 0.05-0.5 m/s, so
lambda = 100 makes 1 cm/s of fuel weigh as much as 1 m of mean observation range: both
terms then shape the reward. Reported with every result as `reward_lambda`."""

SAMPLES_PER_STEP = 10


def reward(fuel_mps: float, observation: float, lam: float = REWARD_LAMBDA) -> float:
    """R = -lambda * fuel + R_o (paper, "Reward model")."""
    return -lam * fuel_mps + observation


def node_ranges(chief: KeplerElements, t_s: np.ndarray, roe_m: np.ndarray) -> np.ndarray:
    """rho_j = ||(Psi(t_j) x_j)[:3]|| [m] for states roe_m (..., 6) at epochs t_s (...)."""
    pos = np.einsum("...ij,...j->...i", rtn_map(chief, t_s)[..., :3, :], roe_m)
    return np.linalg.norm(pos, axis=-1)


def observation_reward(rho_m: np.ndarray, r_koz_m: float,
                       delta_r_m: float = DELTA_R_OBS_M) -> tuple[float, int]:
    """(R_o, window length in nodes) from node ranges rho_0..rho_N (paper, R_o)."""
    rho = np.asarray(rho_m, float)
    n = rho.size - 1
    inside = np.flatnonzero(rho <= r_koz_m + delta_r_m)
    if inside.size == 0:
        return 0.0, 0
    j1, j2 = int(inside[0]), int(inside[-1])
    return -float(rho[j1:j2 + 1].sum()) / n, j2 - j1 + 1


def dense_ranges(chief: KeplerElements, t_s: np.ndarray, roe_m: np.ndarray,
                 dv_rtn_mps: np.ndarray, samples_per_step: int = SAMPLES_PER_STEP
                 ) -> tuple[np.ndarray, np.ndarray]:
    """(times (N S + 1,), ranges (N S + 1,)) of the controlled trajectory, free drift
    between nodes from each post-impulse state, plus the final node. Batched, no loops."""
    t = np.asarray(t_s, float)
    ts, xs = _dense_states(chief, t, roe_m, dv_rtn_mps, samples_per_step)
    ranges = node_ranges(chief, ts, xs)                                  # (N, S)
    rho_n = node_ranges(chief, t[-1:], roe_m[-1:])
    return np.concatenate([ts.ravel(), t[-1:]]), np.concatenate([ranges.ravel(), rho_n])


def _dense_states(chief: KeplerElements, t_s: np.ndarray, roe_m: np.ndarray,
                  dv_rtn_mps: np.ndarray, samples_per_step: int
                  ) -> tuple[np.ndarray, np.ndarray]:
    """(sample times (N, S), free-drift states (N, S, 6)) between the nodes."""
    t = np.asarray(t_s, float)
    S = int(samples_per_step)
    frac = np.arange(S) / S
    ts = t[:-1, None] + frac[None, :] * np.diff(t)[:, None]             # (N, S)
    post = roe_m[:-1] + np.einsum("nij,nj->ni", control_matrix(chief, t[:-1]), dv_rtn_mps)
    phi = stm_j2(chief, t[:-1, None], ts)                                # (N, S, 6, 6)
    return ts, np.einsum("nsij,nj->nsi", phi, post)                      # (N, S, 6)


def dense_positions(chief: KeplerElements, t_s: np.ndarray, roe_m: np.ndarray,
                    dv_rtn_mps: np.ndarray, samples_per_step: int = SAMPLES_PER_STEP
                    ) -> tuple[np.ndarray, np.ndarray]:
    """(times (N S + 1,), RTN positions (N S + 1, 3) [m]) of the samples of `dense_ranges`."""
    t = np.asarray(t_s, float)
    ts, xs = _dense_states(chief, t, roe_m, dv_rtn_mps, samples_per_step)
    pos = np.einsum("...ij,...j->...i", rtn_map(chief, ts)[..., :3, :], xs)  # (N, S, 3)
    pos_n = np.einsum("...ij,...j->...i", rtn_map(chief, t[-1:])[..., :3, :], roe_m[-1:])
    return np.concatenate([ts.ravel(), t[-1:]]), np.concatenate([pos.reshape(-1, 3), pos_n])


def ellipsoid_margins(pos_m: np.ndarray, semi_axes_m: Any) -> np.ndarray:
    """Distance [m] of each RTN position beyond an RTN-aligned keep-out ellipsoid, along
    the ray from the chief: |p| (1 - 1 / ||p / axes||) (negative inside; for a sphere of
    radius r, |p| - r)."""
    p = np.asarray(pos_m, float)
    rng = np.linalg.norm(p, axis=-1)
    scaled = np.linalg.norm(p / np.asarray(semi_axes_m, float), axis=-1)
    return rng - rng / np.maximum(scaled, 1e-300)


def _arrays(t_s: Any, roe_m: Any, dv_rtn_mps: Any) -> tuple[np.ndarray, ...]:
    out = []
    for name, v in (("t_s", t_s), ("roe_m", roe_m), ("dv_rtn_mps", dv_rtn_mps)):
        try:
            a = np.asarray(v, dtype=float)
        except (TypeError, ValueError):
            raise InputError(f"trajectory.{name}", "expected an array of numbers") from None
        if not np.all(np.isfinite(a)):
            raise InputError(f"trajectory.{name}", "must be finite (no NaN or infinity)")
        out.append(a)
    t, x, u = out
    if t.ndim != 1 or t.size < 2:
        raise InputError("trajectory.t_s", f"expected N+1 >= 2 epochs, got shape {t.shape}")
    n = t.size - 1
    if np.any(np.diff(t) <= 0.0):
        raise InputError("trajectory.t_s", "must be strictly increasing")
    if x.shape != (n + 1, 6):
        raise InputError("trajectory.roe_m", f"expected shape ({n + 1}, 6), got {x.shape}")
    if u.shape != (n, 3):
        raise InputError("trajectory.dv_rtn_mps", f"expected shape ({n}, 3), got {u.shape}")
    return t, x, u


def compute_metrics(chief: KeplerElements, t_s: Any, roe_m: Any, dv_rtn_mps: Any,
                    r_koz_m: float, lam: float = REWARD_LAMBDA,
                    samples_per_step: int = SAMPLES_PER_STEP,
                    koz_semi_axes_m: Any = None) -> dict[str, float | int]:
    """Metrics of one trajectory (module docstring); keys as `schemas.Metrics`.

    t_s (N+1,), roe_m (N+1, 6) pre-impulse qnsROE [m], dv_rtn_mps (N, 3), N >= 1. With
    `koz_semi_axes_m` (the scenario's keep-out ellipsoid, in force for safety) the safety
    margin is measured beyond that ellipsoid (`ellipsoid_margins`), else beyond the sphere
    r_koz_m; the observation region stays the sphere r_koz_m + DELTA_R_OBS_M.
    """
    t, x, u = _arrays(t_s, roe_m, dv_rtn_mps)
    if samples_per_step < 1:
        raise ValueError("samples_per_step must be at least 1")
    fuel = float(np.linalg.norm(u, axis=1).sum())
    obs, obs_steps = observation_reward(node_ranges(chief, t, x), r_koz_m)
    if koz_semi_axes_m is None:
        _, dense = dense_ranges(chief, t, x, u, samples_per_step)
        margin = float(dense.min() - r_koz_m)
    else:
        _, pos = dense_positions(chief, t, x, u, samples_per_step)
        margin = float(ellipsoid_margins(pos, koz_semi_axes_m).min())
    return {
        "fuel_mps": fuel,
        "time_s": float(t[-1] - t[0]),
        "observation": obs,
        "observation_steps": obs_steps,
        "safety_margin_m": margin,
        "reward": reward(fuel, obs, lam),
        "reward_lambda": float(lam),
    }


def metrics_from_trajectory(traj: Trajectory, lam: float = REWARD_LAMBDA,
                            samples_per_step: int = SAMPLES_PER_STEP) -> dict[str, float | int]:
    """Recompute the metrics of a trajectory from its scenario, t_s, roe_m and dv_rtn_mps
    alone (its stored `metrics` are ignored)."""
    sc = traj.scenario
    return compute_metrics(traj.chief, traj.t_s, traj.roe_m, traj.dv_rtn_mps, sc.r_koz_m, lam,
                           samples_per_step, sc.koz_semi_axes_rtn_m)
