"""Independent truth propagation: ECI two-body + J2, chief and deputy.

This module must not use the linear models (stm.py); it is their reference. Every truth
run of the product (`propagate_states`, `propagate_pairs`, `min_range_pairs` and what is
built on them: the mean -> osculating maps, `propagate_relative`) uses one vectorised
integrator, the 8th-order Dormand-Prince method (the tableau of scipy's DOP853) at a fixed
step; `propagate_eci` (scipy's adaptive DOP853, rtol 1e-12) is the reference it is tested
against (tests/astro/test_truth_pairs.py, tests/astro/test_truth_integrator.py,
docs/VALIDATION.md).

Mean -> osculating (docs/VALIDATION.md): the linear models act on mean
elements, the truth integrates osculating states, so a truth run must start from
osculating elements whose one-orbit averages are the mean elements.
`mean_to_osculating` (the default of `initial_eci`) does this numerically for the whole
nonsingular set (a, ex, ey, i, RAAN, u); `mean_to_osculating_a` matches the semi-major
axis only and takes the other mean elements as osculating (the usual recipe
for a alone; it leaves an RTN offset of order J2 x separation, docs/VALIDATION.md).
"""

from __future__ import annotations

import importlib.util
import math
import sys
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType
from typing import Literal, NamedTuple

import numpy as np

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
    """Propagate k ECI states (k, 6) together with scipy's adaptive DOP853 (rtol 1e-12,
    atol 1e-7 m): the reference of the fixed-step integrator; returns (len(t_eval), k, 6)
    or the end (k, 6)."""
    from scipy.integrate import solve_ivp  # ~0.4 s to import: only the reference needs it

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
        traj = propagate_states(oe_to_eci(oe), t)
        a_avg = eci_to_oe(traj)[..., 0].mean(axis=0)
        oe[:, 0] += a_mean - a_avg
    return oe


def _secular_rates(oe_mean: np.ndarray) -> np.ndarray:
    """Secular J2 rates (k, 6) of mean elements (k, 6): Vallado (2013) eqs. 9-41 (the
    rates of elements.KeplerElements.secular_rates), for every body from its own a, e, i."""
    a, e, i = oe_mean[:, 0], oe_mean[:, 1], oe_mean[:, 2]
    eta = np.sqrt(1.0 - e**2)
    n = np.sqrt(MU_M3PS2 / a**3)
    kappa = 0.75 * J2 * R_E_M**2 * np.sqrt(MU_M3PS2) / (a**3.5 * eta**4)
    ci = np.cos(i)
    rates = np.zeros_like(oe_mean)
    rates[:, 3] = -2.0 * kappa * ci
    rates[:, 4] = kappa * (5.0 * ci**2 - 1.0)
    rates[:, 5] = n + kappa * eta * (3.0 * ci**2 - 1.0)
    return rates


def secular_mean(oe_mean: np.ndarray, t_s: np.ndarray) -> np.ndarray:
    """Mean elements (k, 6) drifted to times t_s (s,) under secular J2: (s, k, 6), angles
    not wrapped (the same as elements.KeplerElements.at, batched over bodies)."""
    oe = np.atleast_2d(np.asarray(oe_mean, float))
    t = np.asarray(t_s, float)
    return oe[None, :, :] + t[:, None, None] * _secular_rates(oe)[None, :, :]


def to_nonsingular(oe: np.ndarray) -> np.ndarray:
    """Keplerian (..., 6) -> nonsingular (a, ex, ey, i, RAAN, u), u = argp + M."""
    a, e, i, O, w, M = np.moveaxis(np.asarray(oe, float), -1, 0)
    return np.stack([a, e * np.cos(w), e * np.sin(w), i, O, w + M], axis=-1)


def from_nonsingular(x: np.ndarray) -> np.ndarray:
    """Nonsingular (a, ex, ey, i, RAAN, u) (..., 6) -> Keplerian (..., 6)."""
    a, ex, ey, i, O, u = np.moveaxis(np.asarray(x, float), -1, 0)
    w = np.arctan2(ey, ex)
    return np.stack([a, np.hypot(ex, ey), i, O, w, u - w], axis=-1)


def _averaging(oe_mean: np.ndarray, samples: int
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Common epochs t (samples+1,) over the longest window, trapezoid weights, each body's
    window (k,), and the mean targets (k, 6) in the nonsingular set; see
    `mean_to_osculating`."""
    rates = _secular_rates(oe_mean)
    windows = 2.0 * np.pi / (rates[:, 4] + rates[:, 5])
    t = np.linspace(0.0, float(np.max(windows)), samples + 1)
    w = np.full(samples + 1, 1.0 / samples)
    w[[0, -1]] *= 0.5
    target = _window_average(to_nonsingular(secular_mean(oe_mean, t)), w, windows)
    return t, w, windows, target


def _window_average(x: np.ndarray, w: np.ndarray, windows: np.ndarray) -> np.ndarray:
    """Average of samples x (s+1, k, 6) over each body's own window [0, W_k], from the
    trapezoid average over the common grid [0, W], W = max W_k: the part beyond W_k is
    removed to first order in W - W_k (W - W_k ~ 1.5 W |da| / a, 6 ms for da = 5 m). The
    remainder, (W - W_k)^2 x' / (2 W_k), cancels between target and truth for the linear
    drift and is < 1e-7 m for the short-period terms at da = 5 m."""
    W = windows.max()
    return (W * np.einsum("s,skc->kc", w, x) - (W - windows)[:, None] * x[-1]) / windows[:, None]


def _truth_average(osc_ns: np.ndarray, t: np.ndarray, w: np.ndarray, windows: np.ndarray,
                   target: np.ndarray) -> np.ndarray:
    """Each body's window average of the nonsingular osculating elements of the truth
    started from osc_ns (k, 6); angles unwrapped and put on the branch of the target."""
    traj = propagate_states(oe_to_eci(from_nonsingular(osc_ns)), t)
    x = to_nonsingular(eci_to_oe(traj))                                 # (s+1, k, 6)
    for col in (4, 5):
        x[..., col] = np.unwrap(x[..., col], axis=0)
        x[..., col] += 2 * np.pi * np.round((target[:, col] - x[..., col].mean(axis=0))
                                            / (2 * np.pi))
    return _window_average(x, w, windows)


def mean_to_osculating(oe_mean: np.ndarray, iterations: int = 3, samples: int = 64
                       ) -> np.ndarray:
    """Osculating Keplerian elements (k, 6) at t = 0 whose truth trajectories average, over
    one orbit, to the mean elements oe_mean (k, 6) drifting under secular J2.

    Numerical averaging, as commonly done for a alone (docs/VALIDATION.md), applied
    to all six elements of the nonsingular set (a, ex, ey, i, RAAN, u), which stays
    regular for near-circular orbits (not for i near 0 or e near 1):
    - window: one period of each body's mean argument of latitude, W_k = 2 pi / (M' +
      argp'), so that its J2 short-period terms (harmonics of u, a few km in a and in
      a x u here) complete whole cycles. All k bodies are integrated together, one truth
      run over the longest window per iteration (cost: docs/VALIDATION.md), and each
      body's average over its own W_k is taken from the common grid (`_window_average`).
      A window shared by all would bias the faster body's mean a by about
      (W - W_k) / W x a few km, a few mm per 5 m of da, which drifts the deputy
      ~0.06 m per orbit along-track (measured: 1.0 instead of 0.47 m after 10 orbits
      for VALIDATION.md's general state);
    - target: the average over W_k of each body's mean elements drifted by the secular rates
      that the STM assumes (`secular_mean`), so the drift of RAAN, u and the eccentricity
      vector within the window is not mistaken for an offset;
    - averages: trapezoidal rule on `samples` + 1 equally spaced epochs of [0, max W_k]
      (exact for the linear drift); the sampled truth is converted with roe.eci_to_oe, angles
      unwrapped in time and put on the branch of the target;
    - update: osc <- osc + (target - average), plus the along-track coupling of a: raising
      a by da lowers the average of u over W_k by (3/4) n W_k da / a, which is added to u at
      the same step. With it the iteration converges by roughly a factor J2 per step.
      Measured with `mean_residual_m` (tests/astro/test_mean_osculating.py), default chief
      and a deputy 450 m away: largest residual of any element, times a, 37 / 0.8 /
      1.6e-3 m after 1 / 2 / 3 iterations (the default), and 3e-5 m between chief and
      deputy from the second iteration on, which is what the relative motion sees.
    """
    oe_mean = np.atleast_2d(np.asarray(oe_mean, float))
    t, w, windows, target = _averaging(oe_mean, samples)
    u_per_a = 0.75 * np.sqrt(MU_M3PS2 / oe_mean[:, 0] ** 3) * windows / oe_mean[:, 0]
    osc = to_nonsingular(oe_mean)
    for _ in range(iterations):
        step = target - _truth_average(osc, t, w, windows, target)
        step[:, 5] += u_per_a * step[:, 0]
        osc += step
    return from_nonsingular(osc)


def mean_residual_m(oe_mean: np.ndarray, oe_osc: np.ndarray, samples: int = 256
                    ) -> np.ndarray:
    """How well osculating elements oe_osc (k, 6) reproduce the mean elements oe_mean:
    target - truth average (as in `mean_to_osculating`, with `samples` epochs) of
    (a, ex, ey, i, RAAN, u), the last five times the mean a: (k, 6) in metres."""
    oe_mean = np.atleast_2d(np.asarray(oe_mean, float))
    t, w, windows, target = _averaging(oe_mean, samples)
    res = target - _truth_average(to_nonsingular(np.atleast_2d(oe_osc)), t, w, windows,
                                  target)
    res[:, 1:] *= oe_mean[:, :1]
    return res


MeanMatch = Literal["all", "a", "none"]


@dataclass
class TruthResult:
    t_s: np.ndarray          # (T,)
    chief_eci: np.ndarray    # (T, 6)
    deputy_eci: np.ndarray   # (T, 6)
    rtn_m: np.ndarray        # (T, 3) deputy relative position in chief RTN
    rtn_mps: np.ndarray      # (T, 3)


def initial_eci(chief: KeplerElements, x0_roe_m: np.ndarray, match: MeanMatch = "all"
                ) -> tuple[np.ndarray, np.ndarray]:
    """Chief and deputy ECI states at t0 from mean chief elements and mean qnsROE.

    match: "all" (default) `mean_to_osculating`, every element; "a" `mean_to_osculating_a`,
    semi-major axis only; "none" uses the mean elements as osculating (only for checks of
    the chain itself, e.g. with J2 switched off)."""
    c = chief.as_array()
    d = roe_to_oe(c, np.asarray(x0_roe_m, float))
    both = np.stack([c, d])
    if match == "all":
        both = mean_to_osculating(both)
    elif match == "a":
        both = mean_to_osculating_a(both)
    elif match != "none":
        raise ValueError(f"match = {match!r}: expected 'all', 'a' or 'none'")
    eci = oe_to_eci(both)
    return eci[0], eci[1]


def propagate_relative(chief: KeplerElements, x0_roe_m: np.ndarray, t_eval_s: np.ndarray,
                       impulses: list[tuple[float, np.ndarray]] | None = None,
                       match: MeanMatch = "all",
                       start_eci: tuple[np.ndarray, np.ndarray] | None = None) -> TruthResult:
    """Nonlinear relative motion sampled at t_eval_s, RTN impulses (t_s, dv_rtn_mps) applied
    to the deputy (in the chief's RTN frame) at their epochs, before sampling at that epoch
    is *not* done: a sample at an impulse epoch is the pre-impulse state.

    The start is `initial_eci(chief, x0_roe_m, match)` unless start_eci (chief, deputy ECI)
    is given. Between impulses the pair is integrated by `propagate_pairs` (the deputy as
    its difference from the chief, fixed-step DOP853 tableau) with every sample a step
    end (`at_nodes`)."""
    t_eval = np.asarray(t_eval_s, float)
    if start_eci is None:
        c0, d0 = initial_eci(chief, x0_roe_m, match)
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
        # integrate to t_b, sampling in between (the pair: chief and deputy difference)
        grid = np.unique(np.concatenate([[t_a], te, [t_b]]))
        if grid.size > 1:
            c_tr, d_tr = propagate_pairs(state[:1], state[1:], np.zeros(1, np.intp),
                                         grid - t_a, at_nodes=True)
            traj = np.concatenate([c_tr, d_tr], axis=1)
        else:
            traj = state[None]
        idx = np.searchsorted(grid, te)
        out[mask] = traj[idx]
        filled |= mask
        state = traj[-1].copy()
    rho, rho_dot = eci_to_rtn_relative(out[:, 0], out[:, 1])
    return TruthResult(t_eval, out[:, 0], out[:, 1], rho, rho_dot)


# --- batched chief/deputy pairs: fixed-step DOP853 on the relative state ---------------
#
# `propagate_pairs` / `min_range_pairs` integrate every deputy as its ECI difference from
# its own chief, d'' = a(r_c + d) - a(r_c) (the full two-body + J2 acceleration evaluated
# at both bodies, nothing linearised), together with the chiefs' absolute states. The
# integrator is the 8th-order Dormand-Prince method (the 12 stages and weights of scipy's
# DOP853, without its error estimate) at a fixed step, vectorised in numpy over all bodies;
# states at t_eval come from quintic Hermite interpolation between steps (position,
# velocity and acceleration at both ends, no extra right-hand-side calls).



def _dop853_tableau() -> ModuleType:
    """scipy's DOP853 coefficients (scipy/integrate/_ivp/dop853_coefficients.py, a module
    of numpy arrays), read from scipy's own file: importing it by name would first run
    scipy.integrate's __init__ (solve_ivp, quadrature, BVP and scipy.optimize, ~0.4 s of
    every CLI run); the module already imported is used when there is one."""
    name = "scipy.integrate._ivp.dop853_coefficients"
    if name in sys.modules:
        return sys.modules[name]
    scipy_spec = importlib.util.find_spec("scipy")
    assert scipy_spec is not None and scipy_spec.submodule_search_locations
    path = Path(list(scipy_spec.submodule_search_locations)[0]) / "integrate" / "_ivp" \
        / "dop853_coefficients.py"
    spec = importlib.util.spec_from_file_location("_intentguide_dop853", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


_dop853 = _dop853_tableau()

_RK_A = _dop853.A[:_dop853.N_STAGES, :_dop853.N_STAGES]
_RK_B = _dop853.B
_RK_C = _dop853.C[:_dop853.N_STAGES]          # = row sums of _RK_A
# The same method in Runge-Kutta-Nystrom form for r'' = a(r): stage positions
# r_s = r0 + c_s h v0 + h^2 sum_j (A^2)_sj a_j, r1 = r0 + h v0 + h^2 sum_j (b A)_j a_j,
# v1 = v0 + h sum_j b_j a_j (algebraically identical to DOP853's 8th-order solution on the
# first-order system; only the accelerations a_j are combined). Nonzero terms (j, coef):
_RKN_AA = _RK_A @ _RK_A
_RKN_ROWS = tuple(tuple((j, float(_RKN_AA[s, j])) for j in range(s) if _RKN_AA[s, j] != 0.0)
                  for s in range(_dop853.N_STAGES))
_RKN_BA = tuple((j, float(x)) for j, x in enumerate(_RK_B @ _RK_A) if x != 0.0)
_RKN_B = tuple((j, float(b)) for j, b in enumerate(_RK_B) if b != 0.0)
_RKN_BA_ROW = _RK_B @ _RK_A                   # the same weights as rows, for one product
_RK_B_ROW = np.asarray(_RK_B, float)

PAIRS_STEPS_PER_ORBIT = 32
PAIRS_CHUNK = 2048


def _accel_cols(p: np.ndarray, out: np.ndarray) -> None:
    """Two-body + J2 acceleration of positions p (3, n) into out (3, n) [m/s^2]: the
    formula of `_accel_j2`, laid out by component (elementwise, so every column's value
    depends on that column only)."""
    x, y, z = p
    r2 = x * x + y * y + z * z
    ir2 = 1.0 / r2
    ir3 = ir2 * np.sqrt(ir2)
    f = (1.5 * J2 * MU_M3PS2 * R_E_M**2) * ir3 * ir2   # 1.5 J2 mu Re^2 / r^5 (J2 read here:
    #                                                   a check may switch it off)
    g = f * (5.0 * (z * z) * ir2 - 1.0) - MU_M3PS2 * ir3
    np.multiply(x, g, out=out[0])
    np.multiply(y, g, out=out[1])
    np.multiply(z, g - 2.0 * f, out=out[2])


def _pairs_accel(r: np.ndarray, m: int, own: np.ndarray, pos: np.ndarray, out: np.ndarray
                 ) -> None:
    """Accelerations (3, m + kc) into out for the stacked positions r (3, m + kc): columns
    :m chiefs (absolute ECI), columns m: deputies as differences from their chief (local
    chief index own), d'' = a(r_c + d) - a(r_c)."""
    pos[:, :m] = r[:, :m]
    np.add(r[:, m:], np.take(r, own, axis=1), out=pos[:, m:])
    _accel_cols(pos, out)
    out[:, m:] -= np.take(out, own, axis=1)


def _step_bound(chief: np.ndarray, steps_per_orbit: int) -> float:
    """The largest step [s]: the shortest chief period (from the osculating energy) /
    steps_per_orbit."""
    r = np.linalg.norm(chief[:, :3], axis=1)
    v2 = np.sum(chief[:, 3:] ** 2, axis=1)
    a = 1.0 / np.max(2.0 / r - v2 / MU_M3PS2)       # smallest semi-major axis
    if not np.isfinite(a) or a <= 0.0:
        raise ValueError("propagate_pairs: every chief must be on an elliptic orbit")
    return float(2.0 * np.pi * np.sqrt(a**3 / MU_M3PS2) / steps_per_orbit)


def _pair_steps(chief: np.ndarray, t_end: float, steps_per_orbit: int) -> np.ndarray:
    """Step nodes (N + 1,) of [0, t_end]: equal steps of at most `_step_bound`."""
    n = max(1, int(np.ceil(t_end / _step_bound(chief, steps_per_orbit))))
    return np.linspace(0.0, t_end, n + 1)


def _pair_inputs(chief_eci: np.ndarray, deputy_eci: np.ndarray, owner: np.ndarray,
                 t_eval: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    c = np.atleast_2d(np.asarray(chief_eci, float))
    d = np.asarray(deputy_eci, float).reshape(-1, 6)
    own = np.asarray(owner).reshape(-1)
    t = np.asarray(t_eval, float).reshape(-1)
    if c.ndim != 2 or c.shape[1] != 6 or c.shape[0] < 1:
        raise ValueError("chief_eci must be (m, 6) with m >= 1")
    if own.shape[0] != d.shape[0] or (own.size and not np.issubdtype(own.dtype, np.integer)):
        raise ValueError("owner must hold one integer chief index per deputy")
    if own.size and (own.min() < 0 or own.max() >= c.shape[0]):
        raise ValueError("owner indices must lie in [0, m)")
    if t.size < 1 or t[0] != 0.0 or np.any(np.diff(t) <= 0.0):
        raise ValueError("t_eval must be strictly increasing and start at 0")
    if not (np.all(np.isfinite(c)) and np.all(np.isfinite(d)) and np.all(np.isfinite(t))):
        raise ValueError("states and t_eval must be finite")
    return c, d, own.astype(np.intp), t


def _combine(w: np.ndarray, flat: np.ndarray, n_col: int) -> np.ndarray:
    """sum_s w_s flat_s (3, n_col) of stage accelerations flat (s, 3 n_col): numpy's
    einsum loop, every column summed on its own in the same order (no BLAS, whose kernels
    may round a column differently with the array's size), so a column's result does not
    depend on the others."""
    return np.einsum("s,sn->n", w, flat, optimize=False).reshape(3, n_col)


def _pairs_run(c: np.ndarray, d: np.ndarray, own: np.ndarray, t: np.ndarray,
               nodes: np.ndarray, chunk: int, sink) -> None:
    """Integrate the chiefs with each chunk of deputies over the step nodes (increasing,
    nodes[0] = 0, nodes[-1] = t[-1]); for every step, call sink(lo, hi, j0, j1, step,
    thetas) for the samples t[j0:j1] at fractions thetas of the step, step = (y0, f0, y1,
    f1, h) the stacked states (6, m + kc) (chiefs absolute, deputies as differences) and
    derivatives at both ends (for `_Hermite`); first sink(lo, hi, 0, 1, None, None) for
    the start."""
    m, k = c.shape[0], d.shape[0]
    # samples per step: t in (nodes[n], nodes[n + 1]]; t = 0 is the start itself
    step_of = np.clip(np.searchsorted(nodes, t[1:], side="left") - 1, 0, nodes.size - 2)
    bounds = np.searchsorted(step_of, np.arange(nodes.size), side="left") + 1
    chunk = max(1, int(chunk))
    for lo in range(0, max(k, 1), chunk):
        hi = min(k, lo + chunk)
        n_col = m + hi - lo
        own_c = own[lo:hi]
        y = np.empty((6, n_col))
        y[:, :m] = c.T
        y[:, m:] = (d[lo:hi] - c[own_c]).T
        if n_col <= PAIRS_SCALAR_COLUMNS:
            _scalar_chunk(y, m, own_c, t, nodes, bounds, lo, hi, sink)
            continue
        n_st = _RKN_AA.shape[0]
        stages = np.empty((n_st, 3, n_col))                # stage accelerations
        flat = stages.reshape(n_st, 3 * n_col)
        pos = np.empty((3, n_col))
        _pairs_accel(y[:3], m, own_c, pos, stages[0])
        sink(lo, hi, 0, 1, None, None)
        for n in range(nodes.size - 1):
            t0, t1 = nodes[n], nodes[n + 1]
            h = t1 - t0
            w_stage = (h * h) * _RKN_AA                        # (stages, stages)
            r0, v0 = y[:3], y[3:]
            for s in range(1, n_st):
                r = r0 + (_RK_C[s] * h) * v0
                r += _combine(w_stage[s, :s], flat[:s], n_col)
                _pairs_accel(r, m, own_c, pos, stages[s])
            y1 = np.empty_like(y)
            y1[:3] = r0 + h * v0
            y1[:3] += _combine((h * h) * _RKN_BA_ROW, flat, n_col)
            y1[3:] = v0 + _combine(h * _RK_B_ROW, flat, n_col)
            f1 = np.empty((3, n_col))
            _pairs_accel(y1[:3], m, own_c, pos, f1)
            j0, j1 = bounds[n], bounds[n + 1]
            if j1 > j0:
                sink(lo, hi, j0, j1, (y, stages[0].copy(), y1, f1, h), (t[j0:j1] - t0) / h)
            y = y1
            stages[0] = f1


PAIRS_SCALAR_COLUMNS = 8
"""Up to this many columns (chiefs and deputies of a chunk) `_pairs_run` steps each column
in Python floats (`_scalar_chunk`) instead of numpy arrays: the same operations in the
same order on every column, so the same bits (tests/astro/test_truth_pairs.py), without
numpy's per-call cost, which is most of the time of one pair (the open-loop truth of a
plan's verification, an export's ephemeris)."""


def _accel_scalar(x: float, y: float, z: float) -> tuple[float, float, float]:
    """`_accel_cols` of one position, in floats, operation for operation (the same bits)."""
    r2 = x * x + y * y + z * z
    ir2 = 1.0 / r2
    ir3 = ir2 * math.sqrt(ir2)
    f = (1.5 * J2 * MU_M3PS2 * R_E_M**2) * ir3 * ir2
    g = f * (5.0 * (z * z) * ir2 - 1.0) - MU_M3PS2 * ir3
    return x * g, y * g, z * (g - 2.0 * f)


def _accel_columns(r: list[list[float]], m: int, own: list[int]
                   ) -> list[tuple[float, float, float]]:
    """`_pairs_accel` of column positions r (n_col lists of 3): chiefs absolute, deputies
    a(r_c + d) - a(r_c)."""
    out = [_accel_scalar(*p) for p in r[:m]]
    for p, o in zip(r[m:], own, strict=True):
        rc = r[o]
        a = _accel_scalar(p[0] + rc[0], p[1] + rc[1], p[2] + rc[2])
        ac = out[o]
        out.append((a[0] - ac[0], a[1] - ac[1], a[2] - ac[2]))
    return out


def _scalar_chunk(y_np: np.ndarray, m: int, own_c: np.ndarray, t: np.ndarray,
                  nodes: np.ndarray, bounds: np.ndarray, lo: int, hi: int, sink) -> None:
    """`_pairs_run`'s steps of one chunk (its start states y_np (6, n_col)) column by column
    in Python floats: every product and sum of the array code, in its order (the stage
    sums as numpy's einsum makes them: 0 + w_0 a_0 + w_1 a_1 + ...), so the states and the
    sink's arguments are the array code's, bit for bit."""
    n_st = _RKN_AA.shape[0]
    aa = _RKN_AA.tolist()
    ba, bw, cc = _RKN_BA_ROW.tolist(), _RK_B_ROW.tolist(), _RK_C.tolist()
    own = [int(o) for o in own_c]
    cols = y_np.T.tolist()                              # n_col x [r(3), v(3)]
    n_col = len(cols)
    f0 = _accel_columns([p[:3] for p in cols], m, own)
    sink(lo, hi, 0, 1, None, None)
    for n in range(nodes.size - 1):
        t0 = nodes[n]
        h = float(nodes[n + 1] - t0)
        hh = h * h
        stages = [f0]
        for s in range(1, n_st):
            w = [hh * x for x in aa[s][:s]]
            ch = cc[s] * h
            r = []
            for i in range(n_col):
                p = cols[i]
                ri = []
                for q in range(3):
                    acc = 0.0
                    for j in range(s):
                        acc += w[j] * stages[j][i][q]
                    ri.append((p[q] + ch * p[q + 3]) + acc)
                r.append(ri)
            stages.append(_accel_columns(r, m, own))
        wb = [hh * x for x in ba]
        wv = [h * x for x in bw]
        new = []
        for i in range(n_col):
            p = cols[i]
            pos, vel = [], []
            for q in range(3):
                ap = 0.0
                av = 0.0
                for j in range(n_st):
                    a = stages[j][i][q]
                    ap += wb[j] * a
                    av += wv[j] * a
                pos.append((p[q] + h * p[q + 3]) + ap)
                vel.append(p[q + 3] + av)
            new.append(pos + vel)
        f1 = _accel_columns([p[:3] for p in new], m, own)
        j0, j1 = bounds[n], bounds[n + 1]
        if j1 > j0:
            step = (np.array(cols).T, np.array(f0).T, np.array(new).T, np.array(f1).T, h)
            sink(lo, hi, j0, j1, step, (t[j0:j1] - t0) / h)
        cols, f0 = new, f1


class _Hermite:
    """Quintic Hermite interpolant of one step y0 -> y1 (stacked states (6, n) and their
    accelerations f0, f1 (3, n)), from position, velocity and acceleration at both ends, in
    monomial form p(theta) = p0 + theta (h v0 + theta (h^2 a0 / 2 + theta (c3 + ...)))."""

    def __init__(self, y0: np.ndarray, f0: np.ndarray, y1: np.ndarray, f1: np.ndarray,
                 h: float, cols: slice = slice(None)) -> None:
        p0, v0, a0 = y0[:3, cols], y0[3:, cols], f0[:, cols]
        v1, a1 = y1[3:, cols], f1[:, cols]
        dp = y1[:3, cols] - p0
        hv0, hv1 = h * v0, h * v1
        ha0 = h * a0
        h2a0, h2a1 = h * ha0, (h * h) * a1
        self.h, self.y1 = h, y1[:, cols]
        self.p0, self.v0, self.hv0, self.ha0 = p0, v0, hv0, ha0
        self.q2 = 0.5 * h2a0
        self.c3 = 10.0 * dp - 6.0 * hv0 - 4.0 * hv1 - 1.5 * h2a0 + 0.5 * h2a1
        self.c4 = -15.0 * dp + 8.0 * hv0 + 7.0 * hv1 + 1.5 * h2a0 - h2a1
        self.c5 = 6.0 * dp - 3.0 * hv0 - 3.0 * hv1 - 0.5 * h2a0 + 0.5 * h2a1

    def position(self, theta: np.ndarray) -> np.ndarray:
        """Positions (q, 3, n) at fractions theta (q,); theta = 1 gives y1 exactly."""
        th = np.asarray(theta, float)[:, None, None]
        p = self.c5 * th
        p += self.c4
        p *= th
        p += self.c3
        p *= th
        p += self.q2
        p *= th
        p += self.hv0
        p *= th
        p += self.p0
        p[th[:, 0, 0] == 1.0] = self.y1[:3]
        return p

    def velocity(self, theta: np.ndarray) -> np.ndarray:
        """Velocities (q, 3, n) at fractions theta (q,); theta = 1 gives y1 exactly."""
        th = np.asarray(theta, float)[:, None, None]
        v = self.c5 * (5.0 * th / self.h)
        v += self.c4 * (4.0 / self.h)
        v *= th
        v += self.c3 * (3.0 / self.h)
        v *= th
        v += self.ha0
        v *= th
        v += self.v0
        v[th[:, 0, 0] == 1.0] = self.y1[3:]
        return v


def osculating_pairs(chief: KeplerElements, t_s: np.ndarray, roe_m: np.ndarray
                     ) -> tuple[np.ndarray, np.ndarray]:
    """ECI states (k, 6) each of the chief at epochs t_s (k,) and of a deputy at the mean
    qnsROE roe_m (k, 6) from it, both mapped mean -> osculating (`mean_to_osculating`): the
    starts of truth drifts of planned states (`propagate_pairs`, owner = arange(k))."""
    chief_oe = chief.at(np.asarray(t_s, float))
    both = mean_to_osculating(np.concatenate([chief_oe, roe_to_oe(chief_oe, roe_m)]))
    eci = oe_to_eci(both)
    k = chief_oe.shape[0]
    return eci[:k], eci[k:]


def propagate_pairs(chief_eci: np.ndarray, deputy_eci: np.ndarray, owner: np.ndarray,
                    t_eval: np.ndarray, steps_per_orbit: int = PAIRS_STEPS_PER_ORBIT,
                    chunk: int = PAIRS_CHUNK, at_nodes: bool = False
                    ) -> tuple[np.ndarray, np.ndarray]:
    """Batched nonlinear truth of chief/deputy pairs (ECI two-body + J2).

    chief_eci (m, 6), deputy_eci (k, 6) [m, m/s] at t = 0; owner (k,) the index of each
    deputy's chief; t_eval (T,) strictly increasing with t_eval[0] = 0. Returns the
    absolute ECI states chief (T, m, 6) and deputy (T, k, 6) at exactly t_eval (t_eval[0]
    gives the inputs back).

    Method: each deputy is integrated as its difference d from its own chief, d'' =
    a(r_c + d) - a(r_c) with the full two-body + J2 acceleration at both bodies (nothing
    linearised), so that the integration error scales with the separation rather than with
    the 6.7e6 m radius; the chiefs are integrated in absolute ECI alongside. Integrator:
    the 8th-order Dormand-Prince tableau (DOP853's 12 stages, scipy's coefficients) at a
    fixed step (Runge-Kutta-Nystrom form, only accelerations combined), nodes equally
    spaced on [0, t_eval[-1]] with at most (shortest chief period) / steps_per_orbit
    between them (the grid depends only on t_eval[-1], not on the other epochs),
    vectorised in numpy over all bodies; states at t_eval by quintic Hermite interpolation
    (position, velocity, acceleration at both ends of the step). Deputies are processed
    `chunk` at a time with all chiefs (memory O(m + chunk) besides the output); every
    column is computed elementwise, so the result does not depend on `chunk` (bit for
    bit).

    Accuracy (tests/astro/test_truth_pairs.py, docs/VALIDATION.md): against
    `propagate_eci` (DOP853, rtol 1e-12, atol 1e-7 m) from the same states, the RTN
    relative position (`roe.eci_to_rtn_relative`) differs by <= 1 mm over 16 chief orbits
    for separations up to 500 m, chief a 6.6e6-7.6e6 m, e <= 0.005, i 20-98 deg (the
    test asserts 0.1 mm; measured <= 0.021 mm at the default 32 steps per orbit, 0.01 mm
    at 48). The chiefs' absolute ECI positions are good to about 1 cm after 16 orbits
    (the Hermite interpolation between steps; ~1 mm at 48 steps per orbit). The deputy's
    absolute state also carries the rounding of r_c + d (~1e-9 m); for RTN work the
    integrated difference itself is better (`min_range_pairs` uses it).

    at_nodes=True: the step nodes are t_eval itself, every interval split into equal steps
    of at most that bound (as `propagate_states`), so every state at t_eval is a step end,
    not interpolated (for ephemerides: absolute states as good as the integration).
    """
    c, d, own, t = _pair_inputs(chief_eci, deputy_eci, owner, t_eval)
    m, k = c.shape[0], d.shape[0]
    chief_out = np.empty((t.size, m, 6))
    dep_out = np.empty((t.size, k, 6))

    def sink(lo: int, hi: int, j0: int, j1: int, step: tuple | None,
             thetas: np.ndarray | None) -> None:
        if step is None:                                # t = 0: the inputs themselves
            chief_out[0] = c
            dep_out[0, lo:hi] = d[lo:hi]
            return
        assert thetas is not None
        interp = _Hermite(*step)
        own_c = own[lo:hi]
        for x, sl in ((interp.position(thetas), slice(0, 3)),
                      (interp.velocity(thetas), slice(3, 6))):
            if lo == 0:
                chief_out[j0:j1, :, sl] = np.swapaxes(x[:, :, :m], 1, 2)
            dep_out[j0:j1, lo:hi, sl] = np.swapaxes(x[:, :, m:] + x[:, :, own_c], 1, 2)

    nodes = (_refined(t, _step_bound(c, steps_per_orbit)) if at_nodes and t.size > 1
             else _pair_steps(c, float(t[-1]), steps_per_orbit))
    _pairs_run(c, d, own, t, nodes, chunk, sink)
    return chief_out, dep_out


def _refined(t: np.ndarray, h_max: float) -> np.ndarray:
    """The epochs t (increasing) with every interval split into equal steps of at most
    h_max; every epoch of t is a node, bit for bit."""
    n = np.maximum(1, np.ceil(np.diff(t) / h_max).astype(int))
    parts = [t[:1]] + [t[i] + (t[i + 1] - t[i]) * np.arange(1, k + 1) / k
                       for i, k in enumerate(n)]
    nodes = np.concatenate(parts)
    nodes[np.concatenate([[0], np.cumsum(n)])] = t   # the epochs themselves, exactly
    return nodes


def propagate_states(states: np.ndarray, t_eval: np.ndarray,
                     steps_per_orbit: int = PAIRS_STEPS_PER_ORBIT) -> np.ndarray:
    """Absolute ECI states (k, 6) [m, m/s] at t = 0 propagated together (two-body + J2):
    (T, k, 6) at t_eval (T,), strictly increasing from t_eval[0] = 0 (which gives the
    inputs back).

    The integrator of `propagate_pairs` (fixed-step DOP853 tableau, Runge-Kutta-Nystrom
    form, vectorised over the bodies) on nodes that contain every epoch of t_eval, each
    interval split into equal steps of at most (shortest period of the bodies) /
    steps_per_orbit: the states at t_eval are step ends, with no interpolation. Against
    `propagate_eci` (adaptive DOP853, rtol 1e-12): tests/astro/test_truth_integrator.py
    and docs/VALIDATION.md."""
    s = np.atleast_2d(np.asarray(states, float))
    t = np.asarray(t_eval, float).reshape(-1)
    c, d, own, t = _pair_inputs(s, np.empty((0, 6)), np.empty(0, np.intp), t)
    out = np.empty((t.size, c.shape[0], 6))
    out[0] = c
    if t.size == 1:
        return out
    nodes = _refined(t, _step_bound(c, steps_per_orbit))

    def sink(lo: int, hi: int, j0: int, j1: int, step: tuple | None,
             thetas: np.ndarray | None) -> None:
        if step is not None:                 # one epoch, at the step's end (theta = 1)
            out[j0] = step[2].T

    _pairs_run(c, d, own, t, nodes, 1, sink)
    return out


class PairMinimum(NamedTuple):
    """Per deputy (k,): the smallest scaled distance to the keep-out ellipsoid over t_eval,
    min_t sqrt(sum((rho_rtn / semi_axes)^2)) (< 1 inside), its epoch t_s [s] (the first
    if tied) and the RTN relative position there, rtn_m (k, 3) [m]."""
    distance: np.ndarray
    t_s: np.ndarray
    rtn_m: np.ndarray


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b over axis -2 of (..., 3, m) arrays (np.cross's products, without its axis
    moves)."""
    a0, a1, a2 = a[..., 0, :], a[..., 1, :], a[..., 2, :]
    b0, b1, b2 = b[..., 0, :], b[..., 1, :], b[..., 2, :]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-2)


def _rtn_rows(p: np.ndarray, v: np.ndarray) -> np.ndarray:
    """R, T, N unit vectors (..., 3, 3, m) of chief positions / velocities (..., 3, m), the
    definition of `roe.rtn_basis` (rows R, T, N; then the ECI component)."""
    rhat = p / np.sqrt(np.sum(p * p, axis=-2, keepdims=True))
    h = _cross(p, v)
    nhat = h / np.sqrt(np.sum(h * h, axis=-2, keepdims=True))
    that = _cross(nhat, rhat)
    return np.stack([rhat, that, nhat], axis=-3)


def min_range_pairs(chief_eci: np.ndarray, deputy_eci: np.ndarray, owner: np.ndarray,
                    t_eval: np.ndarray, semi_axes_m: np.ndarray | float,
                    steps_per_orbit: int = PAIRS_STEPS_PER_ORBIT,
                    chunk: int = PAIRS_CHUNK) -> PairMinimum:
    """Closest approach of every deputy to a keep-out ellipsoid around its chief, over the
    epochs t_eval, from the same integration as `propagate_pairs` (same arguments; the
    accuracy stated there), without materialising the (T, k, 6) states.

    semi_axes_m: the ellipsoid's semi-axes along R, T, N [m], (3,), (k, 3) per deputy or a
    scalar (a sphere). The RTN relative position rho is that of `roe.eci_to_rtn_relative`
    (chief RTN basis of `roe.rtn_basis`), computed from the integrated difference d
    itself (no cancellation of two 6.7e6 m positions). Memory O((m + chunk) x 6 x 12) and
    O(k) for the result."""
    c, d, own, t = _pair_inputs(chief_eci, deputy_eci, owner, t_eval)
    k = d.shape[0]
    ax = np.asarray(semi_axes_m, float)
    if ax.ndim == 0:
        ax = np.full(3, float(ax))
    if ax.shape not in ((3,), (k, 3)) or np.any(~(ax > 0.0)) or not np.all(np.isfinite(ax)):
        raise ValueError("semi_axes_m must be positive, shaped (3,), (k, 3) or scalar")
    inv_ax = np.broadcast_to(1.0 / ax, (k, 3)).T                  # (3, k)
    best = np.full(k, np.inf)
    best_t = np.zeros(k)
    best_rho = np.zeros((k, 3))

    def update(lo: int, hi: int, j0: int, pc: np.ndarray, vc: np.ndarray, dp: np.ndarray
               ) -> None:
        """Samples t[j0:j0 + q]: chief positions / velocities (q, 3, m), deputy differences
        (q, 3, kc)."""
        rho = _rtn_of(pc, vc, dp, own[lo:hi])                        # (q, 3, kc)
        sc = rho * inv_ax[:, lo:hi]
        s2 = sc[:, 0] * sc[:, 0] + sc[:, 1] * sc[:, 1] + sc[:, 2] * sc[:, 2]   # (q, kc)
        jq = np.argmin(s2, axis=0)                                   # first if tied
        cols = np.arange(hi - lo)
        s2_min = s2[jq, cols]
        better = s2_min < best[lo:hi]
        idx = np.flatnonzero(better)
        best[lo + idx] = s2_min[idx]
        best_t[lo + idx] = t[j0 + jq[idx]]
        best_rho[lo + idx] = rho[jq[idx], :, idx]

    _pairs_run(c, d, own, t, _pair_steps(c, float(t[-1]), steps_per_orbit), chunk,
               _rtn_sink(c, d, own, update))
    return PairMinimum(np.sqrt(best), best_t, best_rho)


def _rtn_of(pc: np.ndarray, vc: np.ndarray, dp: np.ndarray, own: np.ndarray) -> np.ndarray:
    """RTN relative positions (q, 3, kc) from chief positions / velocities (q, 3, m) and
    deputy differences (q, 3, kc) owned by chiefs own (kc,)."""
    basis = _rtn_rows(pc, vc)[..., own]                              # (q, 3, 3, kc)
    return (basis[:, :, 0] * dp[:, None, 0] + basis[:, :, 1] * dp[:, None, 1]
            + basis[:, :, 2] * dp[:, None, 2])


def _rtn_sink(c: np.ndarray, d: np.ndarray, own: np.ndarray, update):
    """A `_pairs_run` sink that calls update(lo, hi, j0, chief positions, chief velocities,
    deputy differences) ((q, 3, m), (q, 3, m), (q, 3, kc)) at the samples of each step."""
    m = c.shape[0]

    def sink(lo: int, hi: int, j0: int, j1: int, step: tuple | None,
             thetas: np.ndarray | None) -> None:
        if step is None:
            dp0 = (d[lo:hi, :3] - c[own[lo:hi], :3]).T
            update(lo, hi, 0, c[None, :, :3].transpose(0, 2, 1), c[None, :, 3:].transpose(0, 2, 1),
                   dp0[None])
            return
        assert thetas is not None
        y0, f0, y1, f1, h = step
        chiefs = _Hermite(y0, f0, y1, f1, h, slice(0, m))
        deps = _Hermite(y0, f0, y1, f1, h, slice(m, None))
        update(lo, hi, j0, chiefs.position(thetas), chiefs.velocity(thetas),
               deps.position(thetas))

    return sink


def rtn_pairs(chief_eci: np.ndarray, deputy_eci: np.ndarray, owner: np.ndarray,
              t_eval: np.ndarray, steps_per_orbit: int = PAIRS_STEPS_PER_ORBIT,
              chunk: int = PAIRS_CHUNK) -> np.ndarray:
    """RTN relative positions (T, k, 3) [m] of every deputy from its chief at t_eval, from
    the integration of `propagate_pairs` (same arguments and accuracy) and computed from
    the integrated difference itself, as `min_range_pairs` (no cancellation of two 6.7e6 m
    positions: differences of nearby deputies keep their digits)."""
    c, d, own, t = _pair_inputs(chief_eci, deputy_eci, owner, t_eval)
    out = np.empty((t.size, 3, d.shape[0]))

    def update(lo: int, hi: int, j0: int, pc: np.ndarray, vc: np.ndarray, dp: np.ndarray
               ) -> None:
        out[j0:j0 + dp.shape[0], :, lo:hi] = _rtn_of(pc, vc, dp, own[lo:hi])

    _pairs_run(c, d, own, t, _pair_steps(c, float(t[-1]), steps_per_orbit), chunk,
               _rtn_sink(c, d, own, update))
    return np.swapaxes(out, 1, 2)
