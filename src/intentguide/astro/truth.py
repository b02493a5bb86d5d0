"""Independent truth propagation: ECI two-body + J2, chief and deputy (scipy DOP853).

This module must not use the linear models (stm.py); it is their reference.
Mean -> osculating: each spacecraft's osculating semi-major axis is chosen so that its
osculating a averaged over one orbit equals the mean value (dynamics.md, "Mean versus
osculating"); the other elements are taken as osculating unchanged.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from .constants import J2, MU_M3PS2, R_E_M
from .elements import KeplerElements
from .roe import eci_to_oe, eci_to_rtn_relative, oe_to_eci, roe_to_oe, rtn_basis

RTOL = 1e-12
ATOL_M = 1e-7


def _accel_j2(r: np.ndarray) -> np.ndarray:
    """Two-body + J2 acceleration for position rows r (k, 3) [m/s^2]."""
    x, y, z = r[:, 0], r[:, 1], r[:, 2]
    r2 = np.sum(r * r, axis=1)
    rn = np.sqrt(r2)
    f = 1.5 * J2 * MU_M3PS2 * R_E_M**2 / (r2 * r2 * rn)
    zz = 5.0 * z * z / r2
    a = -MU_M3PS2 * r / (r2 * rn)[:, None]
    a[:, 0] += f * x * (zz - 1.0)
    a[:, 1] += f * y * (zz - 1.0)
    a[:, 2] += f * z * (zz - 3.0)
    return a


def _rhs(_t: float, y: np.ndarray) -> np.ndarray:
    s = y.reshape(-1, 6)
    out = np.empty_like(s)
    out[:, :3] = s[:, 3:]
    out[:, 3:] = _accel_j2(s[:, :3])
    return out.ravel()


def propagate_eci(states: np.ndarray, t_span: tuple[float, float],
                  t_eval: np.ndarray | None = None) -> np.ndarray:
    """Propagate k ECI states (k, 6) together; returns (len(t_eval), k, 6) or the end (k, 6)."""
    s = np.atleast_2d(np.asarray(states, float))
    if t_span[1] == t_span[0]:
        return s.copy() if t_eval is None else np.broadcast_to(s, (len(t_eval),) + s.shape).copy()
    sol = solve_ivp(_rhs, t_span, s.ravel(), method="DOP853", rtol=RTOL, atol=ATOL_M,
                    t_eval=t_eval, dense_output=False)
    if not sol.success:  # pragma: no cover - DOP853 does not fail on this smooth problem
        raise RuntimeError(f"truth propagation failed: {sol.message}")
    if t_eval is None:
        return sol.y[:, -1].reshape(s.shape)
    return sol.y.T.reshape(len(t_eval), *s.shape)


def mean_to_osculating_a(oe_mean: np.ndarray, iterations: int = 3, samples: int = 64
                         ) -> np.ndarray:
    """Osculating elements (k, 6) whose one-orbit average of osculating a equals the mean a."""
    oe = np.atleast_2d(np.asarray(oe_mean, float)).copy()
    a_mean = oe[:, 0].copy()
    for _ in range(iterations):
        period = 2 * np.pi * np.sqrt(np.max(oe[:, 0]) ** 3 / MU_M3PS2)
        t = np.linspace(0.0, period, samples, endpoint=False)
        traj = propagate_eci(oe_to_eci(oe), (0.0, period), t_eval=t)
        a_avg = eci_to_oe(traj)[..., 0].mean(axis=0)
        oe[:, 0] += a_mean - a_avg
    return oe


@dataclass
class TruthResult:
    t_s: np.ndarray          # (T,)
    chief_eci: np.ndarray    # (T, 6)
    deputy_eci: np.ndarray   # (T, 6)
    rtn_m: np.ndarray        # (T, 3) deputy relative position in chief RTN
    rtn_mps: np.ndarray      # (T, 3)


def initial_eci(chief: KeplerElements, x0_roe_m: np.ndarray, match_mean_a: bool = True
                ) -> tuple[np.ndarray, np.ndarray]:
    """Chief and deputy ECI states at t0 from mean chief elements and mean qnsROE."""
    c = chief.as_array()
    d = roe_to_oe(c, np.asarray(x0_roe_m, float))
    both = np.stack([c, d])
    if match_mean_a:
        both = mean_to_osculating_a(both)
    eci = oe_to_eci(both)
    return eci[0], eci[1]


def propagate_relative(chief: KeplerElements, x0_roe_m: np.ndarray, t_eval_s: np.ndarray,
                       impulses: list[tuple[float, np.ndarray]] | None = None,
                       match_mean_a: bool = True,
                       start_eci: tuple[np.ndarray, np.ndarray] | None = None) -> TruthResult:
    """Nonlinear relative motion sampled at t_eval_s, RTN impulses (t_s, dv_rtn_mps) applied
    to the deputy (in the chief's RTN frame) at their epochs, before sampling at that epoch
    is *not* done: a sample at an impulse epoch is the pre-impulse state."""
    t_eval = np.asarray(t_eval_s, float)
    if start_eci is None:
        c0, d0 = initial_eci(chief, x0_roe_m, match_mean_a)
    else:
        c0, d0 = start_eci
    state = np.stack([c0, d0])
    imp = sorted(impulses or [], key=lambda p: p[0])
    breaks = sorted({0.0, *[float(t) for t, _ in imp], float(t_eval[-1])})
    out = np.empty((t_eval.size, 2, 6))
    filled = np.zeros(t_eval.size, bool)
    imp_iter = {float(t): np.asarray(dv, float) for t, dv in imp}
    for t_a, t_b in zip(breaks[:-1], breaks[1:], strict=False):
        if t_a in imp_iter:
            at_impulse = (t_eval == t_a) & ~filled  # sampled pre-impulse, as documented
            out[at_impulse] = state
            filled |= at_impulse
            R = rtn_basis(state[0])
            state[1, 3:] += R.T @ imp_iter[t_a]
        mask = (t_eval >= t_a) & (t_eval < t_b) & ~filled
        if t_b == breaks[-1]:
            mask |= (t_eval == t_b) & ~filled
        te = t_eval[mask]
        # integrate to t_b, sampling in between
        grid = np.unique(np.concatenate([te, [t_b]]))
        traj = propagate_eci(state, (t_a, t_b), t_eval=grid)
        idx = np.searchsorted(grid, te)
        out[mask] = traj[idx]
        filled |= mask
        state = traj[-1].copy()
    rho, rho_dot = eci_to_rtn_relative(out[:, 0], out[:, 1])
    return TruthResult(t_eval, out[:, 0], out[:, 1], rho, rho_dot)
