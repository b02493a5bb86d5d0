"""CSV exports of a trajectory's burn plan (`scp.burns`: what is executed, the impulses
below the minimum impulse removed and the states re-propagated): the relative states at
the nodes and the burn table, in the chief's RTN frame (R radial, T along-track, N orbit
normal; not CCSDS LVLH). Columns carry units; `epoch_utc` (ISO 8601, Z) is present when
the scenario has an epoch. `notes` (export.validity's warnings, then the burn plan's
summary) come first, each a comment line starting with COMMENT_PREFIX."""

from __future__ import annotations

import csv
import io
from collections.abc import Sequence
from typing import Any

import numpy as np

from ..astro.epochs import Epoch
from ..scp.burns import BurnPlan, burn_plan
from ..scp.trajectory import Trajectory

RELATIVE_COLUMNS = ("node", "t_s", "rtn_r_m", "rtn_t_m", "rtn_n_m", "rtn_vr_mps",
                    "rtn_vt_mps", "rtn_vn_mps")
BURN_COLUMNS = ("node", "t_s", "dv_r_mps", "dv_t_mps", "dv_n_mps", "dv_mps")
COMMENT_PREFIX = "# "


def _epoch(traj: Trajectory) -> Epoch | None:
    text = traj.scenario.epoch_utc
    return Epoch.parse(text) if text is not None else None


def _write(header: list[str], rows: list[list[Any]], notes: Sequence[str]) -> str:
    buf = io.StringIO()
    for note in notes:
        buf.write(f"{COMMENT_PREFIX}{note}\n")
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    w.writerows(rows)
    return buf.getvalue()


def _plan(traj: Trajectory, plan: BurnPlan | None) -> BurnPlan:
    """`plan`, or the burn plan at the trajectory's recorded minimum impulse."""
    return plan if plan is not None else burn_plan(traj, traj.min_impulse_mps)


def relative_csv(traj: Trajectory, notes: Sequence[str] = (),
                 plan: BurnPlan | None = None) -> str:
    """Planned relative states of the burn plan at the nodes (the linear model,
    pre-impulse; the trajectory's rtn_m / rtn_mps where nothing was removed)."""
    plan = _plan(traj, plan)
    t = plan.t_s
    pos, vel = plan.rtn()
    ep = _epoch(traj)
    header = (["epoch_utc"] if ep else []) + list(RELATIVE_COLUMNS)
    stamps = ep.iso_list(t, zulu=True) if ep else []
    rows = [([stamps[j]] if ep else []) + [j, repr(float(t[j]))]
            + [repr(float(v)) for v in (*pos[j], *vel[j])] for j in range(t.size)]
    return _write(header, rows, notes)


def burns_csv(traj: Trajectory, notes: Sequence[str] = (),
              plan: BurnPlan | None = None) -> str:
    """The burn table a person could execute: one row per burn of the burn plan, its UTC
    epoch (when the scenario has one), node, time since the start, RTN delta-v and
    magnitude."""
    plan = _plan(traj, plan)
    ep = _epoch(traj)
    header = (["epoch_utc"] if ep else []) + list(BURN_COLUMNS)
    rows = []
    for j in plan.nodes:
        dv = plan.dv_rtn_mps[j]
        t_j = float(plan.t_s[j])
        rows.append(([ep.iso(t_j, zulu=True)] if ep else []) + [int(j), repr(t_j)]
                    + [repr(float(v)) for v in dv] + [repr(float(np.linalg.norm(dv)))])
    return _write(header, rows, notes)
