"""Whether a trajectory may be exported as a plan (docs/FORMATS.md, "Exports").

An OEM, OPM or CSV reads like a plan to fly; a trajectory that is not one is refused
unless the caller asks for it explicitly (`export --allow-unverified`, the API's
`"allow_unverified": true`), and then the file says so in its first comment lines. Not a
plan: a status other than EXPORTABLE_STATUSES (the solver did not converge), or a
`verification` record (written into trajectory.json by `plan` and by the API's `plan` and
`solve` with verification) that did not pass, or a burn plan (`scp.burns`: the impulses
below the minimum impulse removed, the states re-propagated) that fails its
re-verification. A trajectory without a verification record is taken as its status says;
`intentguide verify` checks it.
"""

from __future__ import annotations

from ..errors import ExportRefused
from ..scp.burns import BurnPlan
from ..scp.trajectory import Trajectory

EXPORTABLE_STATUSES = ("converged", "propagated")
"""Statuses exported as they are: a converged plan, or the linear model's free propagation
(`propagate`: no optimisation that could have failed)."""
WARNING = "WARNING: NOT A VALID PLAN"
"""How the comment lines of a file exported on request begin."""


def problems(traj: Trajectory, plan: BurnPlan | None = None) -> list[tuple[str, str]]:
    """(field, reason) of each way in which traj (flown as `plan`) is not a valid plan; []
    for a valid one."""
    out = []
    status = traj.status
    if status not in EXPORTABLE_STATUSES:
        out.append(("trajectory.status", f"the trajectory's status is {status}, not "
                    "converged"))
    ver = traj.verification
    if ver is not None and ver.get("passed") is not True:
        failed = [str(c.get("name")) for c in ver.get("checks") or []
                  if isinstance(c, dict) and not c.get("passed")]
        out.append(("trajectory.verification", "the trajectory failed verification"
                    + (f" ({'; '.join(failed)})" if failed else "")))
    why = plan.problem() if plan is not None else None
    if why is not None:
        out.append(("min_impulse_mps", why))
    return out


def export_notes(traj: Trajectory, allow_unverified: bool,
                 plan: BurnPlan | None = None) -> list[str]:
    """The comment lines a file of traj (flown as `plan`) must carry: [] for a valid plan;
    for one that is not, ExportRefused (its first problem) unless allow_unverified, else
    one WARNING line per problem. (The CCSDS messages add the burn plan's summary,
    `BurnPlan.summary`, after them.)"""
    found = problems(traj, plan)
    if found and not allow_unverified:
        raise ExportRefused(*found[0])
    return [f"{WARNING}: {reason}; exported only because it was asked for explicitly"
            for _, reason in found]
