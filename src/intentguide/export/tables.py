"""CSV exports: the relative states at the nodes and the burn table, in the chief's RTN
frame (R radial, T along-track, N orbit normal; not CCSDS LVLH). Columns carry units;
`epoch_utc` (ISO 8601, Z) is present when the scenario has an epoch. `notes`
(export.validity's warnings) come first, each a comment line starting with COMMENT_PREFIX."""

from __future__ import annotations

import csv
import io
from collections.abc import Sequence
from typing import Any

import numpy as np

from ..astro.epochs import Epoch
from ..errors import InputError
from .ephemeris import MIN_BURN_MPS

RELATIVE_COLUMNS = ("node", "t_s", "rtn_r_m", "rtn_t_m", "rtn_n_m", "rtn_vr_mps",
                    "rtn_vt_mps", "rtn_vn_mps")
BURN_COLUMNS = ("node", "t_s", "dv_r_mps", "dv_t_mps", "dv_n_mps", "dv_mps")
COMMENT_PREFIX = "# "


def _epoch(traj: dict[str, Any]) -> Epoch | None:
    text = (traj.get("scenario") or {}).get("epoch_utc")
    return Epoch.parse(text) if text is not None else None


def _write(header: list[str], rows: list[list[Any]], notes: Sequence[str]) -> str:
    buf = io.StringIO()
    for note in notes:
        buf.write(f"{COMMENT_PREFIX}{note}\n")
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    w.writerows(rows)
    return buf.getvalue()


def _array(traj: dict[str, Any], key: str, rows: int, cols: int) -> np.ndarray:
    a = np.asarray(traj.get(key) or [], float)
    if a.shape != (rows, cols) or not np.all(np.isfinite(a)):
        raise InputError(f"trajectory.{key}", f"expected {rows} finite rows of {cols}")
    return a


def relative_csv(traj: dict[str, Any], notes: Sequence[str] = ()) -> str:
    """Planned relative states (the trajectory's rtn_m / rtn_mps: the linear model at the
    nodes, pre-impulse)."""
    t = np.asarray(traj.get("t_s") or [], float)
    pos = _array(traj, "rtn_m", t.size, 3)
    vel = _array(traj, "rtn_mps", t.size, 3)
    ep = _epoch(traj)
    header = (["epoch_utc"] if ep else []) + list(RELATIVE_COLUMNS)
    stamps = ep.iso_list(t, zulu=True) if ep else []
    rows = [([stamps[j]] if ep else []) + [j, repr(float(t[j]))]
            + [repr(float(v)) for v in (*pos[j], *vel[j])] for j in range(t.size)]
    return _write(header, rows, notes)


def burns_csv(traj: dict[str, Any], notes: Sequence[str] = ()) -> str:
    """One row per impulse of norm >= MIN_BURN_MPS: node, time, RTN delta-v, magnitude."""
    t = np.asarray(traj.get("t_s") or [], float)
    dv = _array(traj, "dv_rtn_mps", max(t.size - 1, 0), 3)
    ep = _epoch(traj)
    header = (["epoch_utc"] if ep else []) + list(BURN_COLUMNS)
    rows = []
    for j in range(dv.shape[0]):
        mag = float(np.linalg.norm(dv[j]))
        if mag < MIN_BURN_MPS:
            continue
        rows.append(([ep.iso(float(t[j]), zulu=True)] if ep else []) + [j, repr(float(t[j]))]
                    + [repr(float(v)) for v in dv[j]] + [repr(mag)])
    return _write(header, rows, notes)
