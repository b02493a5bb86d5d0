"""Passive-safety certification of a solution: the safety report (safety/report.py) and its
figure; what `plan` and `verify` write as safety.json and safety.png. `solution_safety`
reads an in-memory `scp.api.Solution`, `trajectory_safety` a trajectory JSON dict (the
file boundary: `intentguide verify FILE`, a posted trajectory)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import InputError
from ..safety.draws import MC_DRAWS_PLAN, MC_DRAWS_VERIFY
from ..safety.figure import plot_safety
from ..safety.passive import DRIFT_ORBITS_MAX
from ..safety.report import report_json, safety_report
from ..safety.start import koz_of
from ..scenario.context import chief_elements
from ..schemas import Scenario, Trajectory, parse_model, write_bytes_atomic, write_json_atomic
from .burns import MIN_IMPULSE_DEFAULT_MPS, epoch_stamps, plan_burns, recorded_min_impulse
from .verify import solved_with

if TYPE_CHECKING:  # api imports the solver; verify imports this module
    from ..safety.plan_truth import PlanTruth
    from .api import Solution

__all__ = ["MC_DRAWS_PLAN", "MC_DRAWS_VERIFY", "koz_of", "solution_safety", "solved_with",
           "trajectory_safety", "write_safety"]


def trajectory_safety(traj: dict[str, Any], mc: int = MC_DRAWS_VERIFY, seed: int = 0,
                      truth: bool = True, drift_orbits: float | None = None,
                      min_impulse_mps: float | None = None,
                      shared: PlanTruth | None = None) -> dict[str, Any]:
    """Safety report of a trajectory dict (intentguide.trajectory/1), over the scenario's
    horizon unless drift_orbits is given, its burns those of at least min_impulse_mps
    (None: the trajectory's recorded setting, `scp.burns.recorded_min_impulse`). Raises
    InputError (naming the field) on a malformed trajectory; never on an unsafe one (that
    is the report's content)."""
    t = parse_model(traj, Trajectory, "trajectory")
    sc = parse_model(t.scenario, Scenario, "trajectory.scenario")
    ts = np.asarray(t.t_s, float)
    x = np.asarray(t.roe_m, float)
    u = np.asarray(t.dv_rtn_mps, float).reshape(-1, 3)
    if x.shape != (ts.size, 6) or u.shape[0] != ts.size - 1 or ts.size < 2:
        raise InputError("trajectory.roe_m", f"expected N + 1 >= 2 rows of 6 and N "
                         f"impulses, got {x.shape} and {u.shape}")
    if not np.allclose(ts, np.arange(ts.size) * sc.dt_s):
        raise InputError("trajectory.t_s", "expected nodes j*dt_s, j = 0..N")
    wps = [(w["steps"], w["roe_m"])
           for w in (traj.get("waypoints") or {}).get("waypoints") or []]
    mi = recorded_min_impulse(traj) if min_impulse_mps is None else min_impulse_mps
    return _safety(sc, ts, x, u, str(t.status), mc, seed, truth, drift_orbits,
                   *solved_with(traj), wps=wps, min_impulse_mps=mi, shared=shared)


def solution_safety(sol: Solution, mc: int = MC_DRAWS_VERIFY, seed: int = 0,
                    truth: bool = True, drift_orbits: float | None = None,
                    min_impulse_mps: float | None = None,
                    shared: PlanTruth | None = None) -> dict[str, Any]:
    """Safety report of an in-memory solution, over its scenario's horizon unless
    drift_orbits is given (as `trajectory_safety`; min_impulse_mps None: the default);
    `shared`: the truth drifts it shares with the verification (`scp.verify.plan_truth`)."""
    wps = [(w.steps, w.roe_m) for w in sol.waypoints.waypoints]
    mi = MIN_IMPULSE_DEFAULT_MPS if min_impulse_mps is None else min_impulse_mps
    return _safety(sol.scenario, sol.t_s, sol.roe_m, sol.dv_rtn_mps, sol.status, mc, seed,
                   truth, drift_orbits, sol.result.safety_model, sol.result.missed_burn_safe,
                   wps=wps, min_impulse_mps=mi, shared=shared)


def _safety(sc: Scenario, ts: np.ndarray, x: np.ndarray, u: np.ndarray, status: str, mc: int,
            seed: int, truth: bool, drift_orbits: float | None, model: str,
            missed: bool = False, *, wps: list[tuple[int, Any]],
            min_impulse_mps: float, shared: PlanTruth | None = None) -> dict[str, Any]:
    """The report of the arrays, with the burn plan's record (`scp.burns`) as `burn_plan`:
    what is executed, re-propagated and re-verified; `shared`: the truth drifts computed
    once for the verification and the report."""
    h = sc.drift_orbits if drift_orbits is None else float(drift_orbits)
    if not 0.0 < h <= DRIFT_ORBITS_MAX:
        raise InputError("drift_orbits", f"must lie in (0, {DRIFT_ORBITS_MAX:g}] orbits "
                         f"(got {h!r})")
    if mc < 0:
        raise InputError("mc", f"must be >= 0 draws (got {mc})")
    burns = plan_burns(sc, ts, x, u, wps, model, missed, min_impulse_mps)
    report = safety_report(chief_elements(sc.chief), ts, x, u, koz_of(sc), sc.beta, h, mc=mc,
                           seed=seed, truth=truth, status=status, model=model,
                           missed_burn_safe=missed, min_impulse_mps=burns.min_impulse_mps,
                           shared=shared)
    report["burn_plan"] = burns.to_json(epoch_stamps(sc, ts))
    return report


def write_safety(report: dict[str, Any], out_dir: str | Path, figure: bool = True,
                 png: bytes | None = None) -> list[Path]:
    """Write safety.json (and safety.png: drawn here, or `png` when the caller rendered it,
    `safety.figure.safety_png`) into out_dir atomically; returns the paths."""
    out = Path(out_dir)
    paths = [write_json_atomic(out / "safety.json", report_json(report))]
    if png is not None:
        paths.append(write_bytes_atomic(out / "safety.png", png))
    elif figure:
        paths.append(plot_safety(report, out / "safety.png"))
    return paths
