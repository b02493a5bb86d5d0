"""Passive-safety certification of a trajectory: the safety report (safety/report.py) and
its figure; what `plan` and `verify` write as safety.json and safety.png.
`trajectory_safety` reads a `scp.trajectory.Trajectory`, just solved or read from a file
or a request body."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from ..errors import InputError
from ..safety.draws import MC_DRAWS_PLAN, MC_DRAWS_VERIFY, MC_METHOD_DEFAULT
from ..safety.figure import plot_safety
from ..safety.passive import DRIFT_ORBITS_MAX
from ..safety.report import SafetyReport, safety_report
from ..safety.start import koz_of
from ..scenario.context import chief_elements
from ..schemas import write_bytes_atomic, write_json_atomic
from .burns import epoch_stamps, plan_burns
from .trajectory import Trajectory

if TYPE_CHECKING:  # verify imports this module's peers; the truth type only
    from ..safety.plan_truth import PlanTruth

__all__ = ["MC_DRAWS_PLAN", "MC_DRAWS_VERIFY", "koz_of", "trajectory_safety", "write_safety"]


def trajectory_safety(traj: Trajectory, mc: int = MC_DRAWS_VERIFY, seed: int = 0,
                      truth: bool = True, drift_orbits: float | None = None,
                      min_impulse_mps: float | None = None,
                      shared: PlanTruth | None = None,
                      mc_method: str = MC_METHOD_DEFAULT) -> SafetyReport:
    """Safety report of a trajectory, over the scenario's horizon unless drift_orbits is
    given, its burns those of at least min_impulse_mps (None: the trajectory's recorded
    setting, `Trajectory.min_impulse_mps`); `shared`: the truth drifts it shares with the
    verification (`scp.verify.plan_truth`). Raises InputError (naming the field) on a
    malformed trajectory; never on an unsafe one (that is the report's content). The
    report carries the burn plan's record (`scp.burns`): what is executed, re-propagated
    and re-verified."""
    traj.check_grid()
    sc, ts, x, u = traj.scenario, traj.t_s, traj.roe_m, traj.dv_rtn_mps
    mi = traj.min_impulse_mps if min_impulse_mps is None else min_impulse_mps
    model, missed = traj.safety_model, traj.missed_burn_safe
    h = sc.drift_orbits if drift_orbits is None else float(drift_orbits)
    if not 0.0 < h <= DRIFT_ORBITS_MAX:
        raise InputError("drift_orbits", f"must lie in (0, {DRIFT_ORBITS_MAX:g}] orbits "
                         f"(got {h!r})")
    if mc < 0:
        raise InputError("mc", f"must be >= 0 draws (got {mc})")
    burns = plan_burns(sc, ts, x, u, traj.waypoint_pairs, model, missed, mi)
    report = safety_report(chief_elements(sc.chief), ts, x, u, koz_of(sc), sc.beta, h, mc=mc,
                           seed=seed, truth=truth, status=traj.status, model=model,
                           missed_burn_safe=missed, min_impulse_mps=burns.min_impulse_mps,
                           shared=shared, mc_method=mc_method)
    return report.with_burn_plan(burns.to_json(epoch_stamps(sc, ts)))


def write_safety(report: SafetyReport, out_dir: str | Path, figure: bool = True,
                 png: bytes | None = None) -> list[Path]:
    """Write safety.json (and safety.png: drawn here, or `png` when the caller rendered it,
    `safety.figure.safety_png`) into out_dir atomically; returns the paths."""
    out = Path(out_dir)
    paths = [write_json_atomic(out / "safety.json", report.to_json())]
    if png is not None:
        paths.append(write_bytes_atomic(out / "safety.png", png))
    elif figure:
        paths.append(plot_safety(report, out / "safety.png"))
    return paths
