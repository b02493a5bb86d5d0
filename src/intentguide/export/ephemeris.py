"""Absolute chief and deputy states of a trajectory from the nonlinear truth.

The linear model plans mean ROE; absolute states are what the planned impulses do to the
real (osculating) orbits, so they come from the two-body + J2 truth (astro/truth.py),
started from the scenario's osculating ECI states when its input gave them
(scenario/inputs.py `start_states`) and otherwise from the mean elements
(truth.initial_eci), with each burn of the trajectory's burn plan (`scp.burns`: the
impulses of at least the minimum impulse, retargeted) applied to the deputy at its node in
the chief's RTN frame. With an epoch the truth runs in the true-of-date frame of the epoch
(J2 about the true pole, astro/pole.py) and the states are rotated back into the
scenario's eci_frame. Between nodes the states are sampled `samples_per_step` times per
step. The deputy's ephemeris is
cut at every burn into arcs (a velocity jump must not be interpolated across: CCSDS
502.0-B-3, OEM segments at discontinuities); an arc starts with the post-impulse state.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..astro.epochs import Epoch
from ..astro.pole import rotate_states
from ..astro.roe import rtn_basis
from ..astro.truth import propagate_relative
from ..errors import InputError
from ..scenario.context import chief_elements
from ..scenario.inputs import dynamics_rotation, start_states
from ..schemas import Scenario
from ..scp.burns import BurnPlan, burn_plan
from ..scp.trajectory import Trajectory

DEFAULT_SAMPLES_PER_STEP = 10


@dataclass
class Arc:
    t_s: np.ndarray       # (m,) seconds since the epoch
    states: np.ndarray    # (m, 6) [m, m/s] in the scenario's eci_frame


@dataclass
class Burn:
    node: int
    t_s: float
    dv_rtn_mps: np.ndarray  # (3,)


@dataclass
class Ephemeris:
    scenario: Scenario
    epoch: Epoch | None
    chief: Arc
    deputy_arcs: list[Arc]
    burns: list[Burn]
    t_nodes_s: np.ndarray
    source: str           # how the truth was started (for the files' comments)
    plan: BurnPlan        # the burn plan whose burns the deputy flies


def _dense_grid(t_nodes: np.ndarray, samples_per_step: int) -> np.ndarray:
    frac = np.arange(samples_per_step) / samples_per_step
    inner = (t_nodes[:-1, None] + frac[None, :] * np.diff(t_nodes)[:, None]).ravel()
    return np.concatenate([inner, t_nodes[-1:]])


def ephemeris_of(traj: Trajectory, samples_per_step: int = DEFAULT_SAMPLES_PER_STEP,
                 plan: BurnPlan | None = None) -> Ephemeris:
    """The truth ephemeris of a trajectory (module docstring), flying `plan`
    (None: the burn plan at the trajectory's recorded minimum impulse)."""
    if samples_per_step < 1:
        raise InputError("samples_per_step", f"must be a positive integer (got "
                         f"{samples_per_step})")
    sc = traj.scenario
    t_nodes = traj.t_s
    dv = traj.dv_rtn_mps
    if t_nodes.size < 2 or np.any(np.diff(t_nodes) <= 0) or t_nodes[0] != 0.0:
        raise InputError("trajectory.t_s", "expected increasing node times from 0 (N >= 1)")
    if dv.shape[0] != t_nodes.size - 1 or not np.all(np.isfinite(dv)):
        raise InputError("trajectory.dv_rtn_mps", f"expected {t_nodes.size - 1} finite rows "
                         "of 3 (one per node but the last)")
    if plan is None:
        plan = burn_plan(traj, traj.min_impulse_mps)
    burns = [Burn(int(j), float(t_nodes[j]), plan.dv_rtn_mps[j]) for j in plan.nodes]
    t = _dense_grid(t_nodes, samples_per_step)
    start = start_states(sc)
    pole = dynamics_rotation(sc)   # eci_frame -> the truth's frame (true of date, epoch)
    start_dyn = (None if start is None else
                 (rotate_states(start[0], pole), rotate_states(start[1], pole)))
    res = propagate_relative(chief_elements(sc), np.asarray(sc.x0_roe_m, float), t,
                             [(b.t_s, b.dv_rtn_mps) for b in burns], start_eci=start_dyn)
    source = ("the input's osculating states (scenario.input.start_eci)" if start is not None
              else "the mean elements (mean -> osculating map, truth.initial_eci)")
    chief_eci = rotate_states(res.chief_eci, pole.T)
    deputy = rotate_states(res.deputy_eci, pole.T)
    cuts = [0] + [int(np.searchsorted(t, b.t_s)) for b in burns if b.t_s > 0.0] + [t.size - 1]
    post = {b.t_s: b.dv_rtn_mps for b in burns}
    arcs = []
    for lo, hi in zip(cuts[:-1], cuts[1:], strict=True):
        seg = deputy[lo:hi + 1].copy()
        if t[lo] in post:  # the arc starts just after the impulse at its first node
            seg[0, 3:] += rtn_basis(chief_eci[lo]).T @ post[t[lo]]
        arcs.append(Arc(t[lo:hi + 1], seg))
    epoch = Epoch.parse(sc.epoch_utc) if sc.epoch_utc is not None else None
    return Ephemeris(sc, epoch, Arc(t, chief_eci), arcs, burns, t_nodes, source, plan)
