"""The trajectory (intentguide.trajectory/1, interfaces.md): one typed, immutable object for
a solve or a propagation, with its reader and its writer side by side.

`Trajectory.from_json` reads a decoded file or request body (schema, scenario, array shapes
checked, one InputError naming the field); `Trajectory.to_json` writes the file's dict;
`Trajectory.of_solution` and `Trajectory.of_arrays` make it from the solver's `Solution`
or from node states and impulses. Verification, certification, metrics, export, figures
and the console take this object; none of them reads a trajectory dict.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any

import numpy as np

from ..astro.constants import MIN_IMPULSE_DEFAULT_MPS, MIN_IMPULSE_MAX_MPS
from ..astro.stm import rtn_map
from ..errors import InputError
from ..gitinfo import code_version
from ..safety.passive import SAFETY_MODEL_DEFAULT, check_model
from ..scenario.context import chief_elements
from ..schemas import TRAJECTORY_SCHEMA, Plan, Scenario, Waypoints, dump, json_safe, parse_model
from ..schemas import Trajectory as TrajectoryModel

if TYPE_CHECKING:  # api imports the solver: reading a trajectory file does not need it
    from ..astro.elements import KeplerElements
    from .api import Solution

_KNOWN = frozenset(TrajectoryModel.model_fields) - {"schema_"} | {"schema"}
"""The keys of the format itself; every other key of a file is kept as a record
(`Trajectory.records`: the verification, the burn plan, the truth positions)."""


def check_min_impulse(value: float, field: str = "min_impulse_mps") -> float:
    """The minimum impulse (`scp.burns`) as a float in [0, MIN_IMPULSE_MAX_MPS], else
    InputError naming `field`."""
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(
            value) or not 0.0 <= value <= MIN_IMPULSE_MAX_MPS:
        raise InputError(field, f"must be a number of m/s in [0, {MIN_IMPULSE_MAX_MPS:g}] "
                         f"(got {value!r})")
    return float(value)


def _shape(data: dict[str, Any], key: str, rows: int, cols: int, prefix: str) -> None:
    v = data[key]
    if not isinstance(v, list) or len(v) != rows:
        got = len(v) if isinstance(v, list) else type(v).__name__
        raise InputError(f"{prefix}.{key}", f"expected {rows} rows, got {got}")
    for j, row in enumerate(v):
        if not isinstance(row, list) or len(row) != cols:
            raise InputError(f"{prefix}.{key}[{j}]", f"expected a list of {cols} numbers")


def _frozen(a: Any, cols: int) -> np.ndarray:
    out = np.array(a, float).reshape(-1, cols) if cols else np.array(a, float)
    out.setflags(write=False)
    return out


@dataclass(frozen=True)
class Trajectory:
    """A trajectory: its scenario, plan and waypoints (None for a propagation), status,
    the node times t_s (N+1,) [s], pre-impulse qnsROE roe_m (N+1, 6) [m], impulses
    dv_rtn_mps (N, 3) [m/s], RTN positions rtn_m and velocities rtn_mps (N+1, 3) of the
    linear map Psi, the stored metrics (None: not computed, or not a result), the solver's
    record, the code version and the further records in file order (`records`:
    `verification`, `burn_plan`, `truth_rtn_m`). The arrays are read-only."""

    scenario: Scenario
    status: str
    t_s: np.ndarray
    roe_m: np.ndarray
    dv_rtn_mps: np.ndarray
    rtn_m: np.ndarray
    rtn_mps: np.ndarray
    plan: Plan | None = None
    waypoints: Waypoints | None = None
    metrics: Mapping[str, Any] | None = None
    solver: Mapping[str, Any] | None = None
    version: str = ""
    records: Mapping[str, Any] = field(default_factory=dict)

    # --- reading and writing ---------------------------------------------------------
    @classmethod
    def from_json(cls, data: Any, prefix: str = "trajectory") -> Trajectory:
        """A decoded trajectory JSON (a file's or a request body's): its schema, scenario,
        plan, waypoints and array shapes checked (JSON types strictly, as every file is
        read: `schemas.parse_model`), InputError naming the field otherwise; the one reader
        of a trajectory for every front end."""
        model = parse_model(data, TrajectoryModel, prefix, strict=True)
        sc = parse_model(model.scenario, Scenario, f"{prefix}.scenario", strict=True)
        n = len(model.t_s) - 1
        if n < 1:
            raise InputError(f"{prefix}.t_s", f"expected N+1 >= 2 epochs, got {n + 1}")
        for key, rows, cols in (("roe_m", n + 1, 6), ("dv_rtn_mps", n, 3),
                                ("rtn_m", n + 1, 3), ("rtn_mps", n + 1, 3)):
            _shape(data, key, rows, cols, prefix)
        if "truth_rtn_m" in data:
            _shape(data, "truth_rtn_m", n + 1, 3, prefix)
        plan = (parse_model(data["plan"], Plan, f"{prefix}.plan", strict=True)
                if data.get("plan") is not None else None)
        wps = (parse_model(data["waypoints"], Waypoints, f"{prefix}.waypoints", strict=True)
               if data.get("waypoints") is not None else None)
        return cls(sc, str(data["status"]), _frozen(data["t_s"], 0),
                   _frozen(data["roe_m"], 6), _frozen(data["dv_rtn_mps"], 3),
                   _frozen(data["rtn_m"], 3), _frozen(data["rtn_mps"], 3), plan, wps,
                   data.get("metrics"), data.get("solver"), str(data["version"]),
                   {k: v for k, v in data.items() if k not in _KNOWN})

    def to_json(self) -> dict[str, Any]:
        """The trajectory JSON dict (intentguide.trajectory/1), strict JSON (non-finite
        floats as None): what `plan`, `solve` and `propagate` write and the console answers."""
        return json_safe({
            "schema": TRAJECTORY_SCHEMA, "scenario": dump(self.scenario),
            "plan": dump(self.plan) if self.plan is not None else None,
            "waypoints": dump(self.waypoints) if self.waypoints is not None else None,
            "status": self.status, "t_s": self.t_s.tolist(), "roe_m": self.roe_m.tolist(),
            "dv_rtn_mps": self.dv_rtn_mps.tolist(), "rtn_m": self.rtn_m.tolist(),
            "rtn_mps": self.rtn_mps.tolist(),
            "metrics": None if self.metrics is None else dict(self.metrics),
            "solver": None if self.solver is None else dict(self.solver),
            "version": self.version, **self.records})

    @classmethod
    def of_arrays(cls, scenario: Scenario, t_s: np.ndarray, x: np.ndarray, u: np.ndarray,
                  status: str, plan: Plan | None = None, waypoints: Waypoints | None = None,
                  solver: Mapping[str, Any] | None = None,
                  metrics: Mapping[str, Any] | None = None, **records: Any) -> Trajectory:
        """The trajectory of node states x (N+1, 6) and impulses u (N, 3) at t_s, its RTN
        states from the linear map Psi of each node, metrics as computed by the caller."""
        t = _frozen(t_s, 0)
        x = _frozen(x, 6)
        rtn = np.einsum("jab,jb->ja", rtn_map(chief_elements(scenario), t), x)
        return cls(scenario, status, t, x, _frozen(u, 3), _frozen(rtn[:, :3], 3),
                   _frozen(rtn[:, 3:], 3), plan, waypoints,
                   None if metrics is None else dict(metrics),
                   None if solver is None else dict(solver), code_version(), records)

    @classmethod
    def of_solution(cls, sol: Solution, metrics: Mapping[str, Any] | None) -> Trajectory:
        """The trajectory of a solve (the solver's record included), with its metrics."""
        return cls.of_arrays(sol.scenario, sol.t_s, sol.roe_m, sol.dv_rtn_mps, sol.status,
                             sol.plan, sol.waypoints, sol.result.solver_info(), metrics)

    # --- derived copies --------------------------------------------------------------
    def with_record(self, key: str, value: Any) -> Trajectory:
        """This trajectory with the record `key` (`verification`, `burn_plan`) set."""
        return replace(self, records={**self.records, key: value})

    def without_metrics(self) -> Trajectory:
        """This trajectory with no metrics (an iterate's numbers are no results)."""
        return replace(self, metrics=None)

    # --- what the consumers read -----------------------------------------------------
    @property
    def converged(self) -> bool:
        return self.status == "converged"

    @property
    def chief(self) -> KeplerElements:
        """The chief's mean elements at t = 0 (`scenario.context.chief_elements`)."""
        return chief_elements(self.scenario)

    @property
    def steps(self) -> int:
        """N, the number of steps."""
        return int(self.t_s.size - 1)

    @property
    def waypoint_pairs(self) -> list[tuple[int, list[float]]]:
        """(steps, roe_m) of each waypoint (empty for a propagation)."""
        return ([] if self.waypoints is None else
                [(w.steps, w.roe_m) for w in self.waypoints.waypoints])

    @property
    def waypoint_nodes(self) -> list[int]:
        """Node indices j_k = d_1 + ... + d_k of the waypoints (empty if none)."""
        return [int(v) for v in np.cumsum([s for s, _ in self.waypoint_pairs])]

    @property
    def safety_model(self) -> str:
        """The safety model it was solved under (`solver.safety_model`; absent: the
        default model, which is never stricter than the paper's, so a file written before
        the key existed verifies as it did); InputError on an unknown name."""
        return check_model((self.solver or {}).get("safety_model", SAFETY_MODEL_DEFAULT),
                           "trajectory.solver.safety_model")

    @property
    def missed_burn_safe(self) -> bool:
        """Whether it was solved with missed-burn rows (`solver.missed_burn_safe`)."""
        return bool((self.solver or {}).get("missed_burn_safe", False))

    @property
    def min_impulse_mps(self) -> float:
        """The minimum impulse its `burn_plan` record was made with (written by `plan` and
        `solve`), else the default; InputError on a value outside its range."""
        rec = self.records.get("burn_plan")
        value = rec.get("min_impulse_mps") if isinstance(rec, dict) else None
        if value is None:
            return MIN_IMPULSE_DEFAULT_MPS
        return check_min_impulse(value, "trajectory.burn_plan.min_impulse_mps")

    @property
    def verification(self) -> Mapping[str, Any] | None:
        """Its verification record (`plan`, `solve --verify`), None when not verified."""
        rec = self.records.get("verification")
        return rec if isinstance(rec, dict) else None

    @property
    def truth_rtn_m(self) -> np.ndarray | None:
        """The nonlinear truth positions at the nodes (N+1, 3) of `propagate --truth`."""
        rec = self.records.get("truth_rtn_m")
        return None if rec is None else np.asarray(rec, float)

    def check_grid(self) -> None:
        """InputError `trajectory.t_s` unless the nodes are j*dt_s, j = 0..N, N >= 1 (what
        the verification, the safety report and the burn plan need)."""
        ts = self.t_s
        if ts.size < 2 or not np.allclose(ts, np.arange(ts.size) * self.scenario.dt_s):
            raise InputError("trajectory.t_s", "expected nodes j*dt_s, j = 0..N with N >= 1")
