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
from ..safety.passive import DRIFT_ORBITS_MAX, SAFETY_MODEL_DEFAULT, check_model
from ..safety.report import report_json, safety_report
from ..safety.start import koz_of
from ..scenario.context import chief_elements
from ..schemas import Scenario, Trajectory, parse_model, write_bytes_atomic, write_json_atomic

if TYPE_CHECKING:  # api imports the solver; verify imports this module
    from ..safety.plan_truth import PlanTruth
    from .api import Solution

__all__ = ["MC_DRAWS_PLAN", "MC_DRAWS_VERIFY", "koz_of", "solution_safety",
           "trajectory_safety", "write_safety"]


def trajectory_safety(traj: dict[str, Any], mc: int = MC_DRAWS_VERIFY, seed: int = 0,
                      truth: bool = True, drift_orbits: float | None = None,
                      shared: PlanTruth | None = None) -> dict[str, Any]:
    """Safety report of a trajectory dict (intentguide.trajectory/1), over the scenario's
    horizon unless drift_orbits is given. Raises InputError (naming the field) on a
    malformed trajectory; never on an unsafe one (that is the report's content)."""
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
    return _safety(sc, ts, x, u, str(t.status), mc, seed, truth, drift_orbits,
                   *solved_with(traj), shared=shared)


def solution_safety(sol: Solution, mc: int = MC_DRAWS_VERIFY, seed: int = 0,
                    truth: bool = True, drift_orbits: float | None = None,
                    shared: PlanTruth | None = None) -> dict[str, Any]:
    """Safety report of an in-memory solution, over its scenario's horizon unless
    drift_orbits is given (as `trajectory_safety`); `shared`: the truth drifts it shares
    with the verification (`scp.verify.plan_truth`)."""
    return _safety(sol.scenario, sol.t_s, sol.roe_m, sol.dv_rtn_mps, sol.status, mc, seed,
                   truth, drift_orbits, sol.result.safety_model, sol.result.missed_burn_safe,
                   shared)


def solved_with(traj: dict[str, Any]) -> tuple[str, bool]:
    """(safety model, missed-burn rows) a trajectory dict was solved under
    (`solver.safety_model`, `solver.missed_burn_safe`; absent: the default model, which is
    never stricter than the paper's, so a file written before the keys existed verifies as
    it did, and no missed-burn rows)."""
    solver = traj.get("solver") or {}
    model = check_model(solver.get("safety_model", SAFETY_MODEL_DEFAULT),
                        "trajectory.solver.safety_model")
    return model, bool(solver.get("missed_burn_safe", False))


def _safety(sc: Scenario, ts: np.ndarray, x: np.ndarray, u: np.ndarray, status: str, mc: int,
            seed: int, truth: bool, drift_orbits: float | None, model: str,
            missed: bool = False, shared: PlanTruth | None = None) -> dict[str, Any]:
    h = sc.drift_orbits if drift_orbits is None else float(drift_orbits)
    if not 0.0 < h <= DRIFT_ORBITS_MAX:
        raise InputError("drift_orbits", f"must lie in (0, {DRIFT_ORBITS_MAX:g}] orbits "
                         f"(got {h!r})")
    if mc < 0:
        raise InputError("mc", f"must be >= 0 draws (got {mc})")
    return safety_report(chief_elements(sc.chief), ts, x, u, koz_of(sc), sc.beta, h, mc=mc,
                         seed=seed, truth=truth, status=status, model=model,
                         missed_burn_safe=missed, shared=shared)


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
