"""The console's one bridge to the library: JSON request bodies in, JSON answers out.

Every function takes the decoded request body (a dict) and returns a JSON-ready dict, or
raises `InputError` naming the field as the CLI does (`scenario.chief.e`, `plan.b_seq[1]`,
`waypoints.waypoints[0].roe_m`; the library names `intent`, `behaviors[k]`, `seed`, which
the CLI shows as its flags and the API as the body keys). This is the only module of
`serve` that knows library internals: when the library's API changes (the typed Solution,
the decision stage, the safety report, the export package), this file is re-pointed and
the app and the page stay as they are.

The functions run in worker processes (`app.py`); they are top-level and take and return
plain data, so they pickle. Loaded stages (the neural models) are cached per process.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import InputError
from ..export import burns_csv, ephemeris_of, export_notes, oem_kvn, oem_xml, opm_kvn, relative_csv
from ..export.ephemeris import DEFAULT_SAMPLES_PER_STEP
from ..export.opm import DEFAULT_ISP_S, DEFAULT_MASS_KG
from ..intent.resolve import request_intent
from ..jobs import plan as run_plan
from ..jobs import plan_request, solve_request
from ..jobs import solve as run_solve
from ..jobs.plan import DEFAULT_MC, DEFAULT_STAGE, MAX_SEED, reasoner_stage, waypointer_stage
from ..limits import DEFAULT_SEARCH, MAX_MC, MAX_SAMPLES_PER_STEP, MAX_SEARCH
from ..pipeline import REASONERS, WAYPOINTERS, parse_behaviors
from ..plotting import dense_rtn
from ..safety.draws import MC_METHOD_DEFAULT, MC_METHODS
from ..safety.start import scenario_domain_overlaps
from ..scenario.context import ScenarioContext
from ..scenario.domains import X0_TOL_M, boxes, distances, domain_of, domain_scale
from ..scenario.inputs import parse_scenario
from ..schemas import Plan, Waypoints, default_scenario, dump, json_safe, loads_json, parse_model
from ..scp import verify as scp_verify
from ..scp.burns import MIN_IMPULSE_DEFAULT_MPS, burn_plan, check_min_impulse
from ..scp.certify import trajectory_safety
from ..scp.trajectory import Trajectory
from ..scp.verify import plan_truth
from ..vocab import BEHAVIOR_IDS, METRICS, MISSIONS

if TYPE_CHECKING:  # imported by the functions that run a job, in the workers
    from ..safety.report import SafetyReport
    from ..scp.trajectory import Trajectory

FAN_STRIDE = 4
"""Every FAN_STRIDE-th drift sample of the safety report's arcs goes to the page's drift
fan (the report samples 240 per orbit; 60 draw the same curve)."""
FAN_DECIMALS = 3
"""Rounding [mm] of the drift fan's positions (a smaller answer; plotted, not computed on)."""


# --- small checked readers of body fields -------------------------------------------------
def _obj(body: Any, field: str) -> dict[str, Any]:
    if not isinstance(body, dict):
        raise InputError(field, f"expected a JSON object, got {type(body).__name__}")
    return body


def _int(body: dict[str, Any], key: str, default: int, lo: int, hi: int) -> int:
    v = body.get(key, default)
    if isinstance(v, bool) or not isinstance(v, int):
        raise InputError(key, f"expected an integer, got {json.dumps(v)[:40]}")
    if not lo <= v <= hi:
        raise InputError(key, f"expected an integer in [{lo}, {hi}], got {v}")
    return v


def _bool(body: dict[str, Any], key: str, default: bool) -> bool:
    v = body.get(key, default)
    if not isinstance(v, bool):
        raise InputError(key, f"expected true or false, got {json.dumps(v)[:40]}")
    return v


def _choice(body: dict[str, Any], key: str, default: str, choices: Any) -> str:
    v = body.get(key, default)
    if not isinstance(v, str) or v not in choices:
        raise InputError(key, f"unknown {key} {v!r} (expected one of "
                         f"{', '.join(sorted(choices))})")
    return v


SOLVE_KEYS = ("safety_model", "waypoint_regions", "missed_burn_safe", "min_impulse_mps")
"""The solver options of a plan or solve body (`scp.solver.operator_settings`) and the
burn plan's minimum impulse (`scp.burns`)."""


def min_impulse_of(body: dict[str, Any], default: float | None = None) -> float:
    """The body's `min_impulse_mps` (`scp.burns.check_min_impulse`), else `default` (None:
    the library's default)."""
    if body.get("min_impulse_mps") is None:
        return MIN_IMPULSE_DEFAULT_MPS if default is None else default
    return check_min_impulse(body["min_impulse_mps"], "min_impulse_mps")


def mc_method_of(body: dict[str, Any]) -> str:
    """The body's `mc_method` (`safety.draws.MC_METHODS`), else the default."""
    return _choice(body, "mc_method", MC_METHOD_DEFAULT, MC_METHODS)


def _known_keys(body: dict[str, Any], allowed: tuple[str, ...]) -> None:
    for k in body:
        if k not in allowed:
            raise InputError(str(k), f"unknown field (expected some of {', '.join(allowed)})")


def parse_strict(data: Any, model: Any, prefix: str) -> Any:
    """A file model from a body field, as the CLI reads a file (`schemas.parse_model`,
    strict: a string or a boolean where a number is expected is an error, not coerced; the
    format's `schema` key is required); InputError naming the field."""
    return parse_model(data, model, prefix, strict=True)


# --- scenario, intent ----------------------------------------------------------------
def scenario_of(body: dict[str, Any]) -> Any:
    """The body's `scenario`: an object (intentguide.scenario/1, in any input form a file
    may take: mean or osculating elements, ECI, TLE; an ROE, RTN or ECI deputy) or
    "default". File paths are not accepted: the page reads a file and posts its content."""
    if "scenario" not in body:
        raise InputError("scenario", "is required (an intentguide.scenario/1 object or "
                         "\"default\")")
    spec = body["scenario"]
    if spec == "default":
        return default_scenario()
    if isinstance(spec, str):
        raise InputError("scenario", "expected an object or \"default\" (file paths are not "
                         "accepted: post the file's content)")
    return parse_scenario(spec)  # every input form of a scenario file (docs/FORMATS.md)


def intent_of(body: dict[str, Any]) -> list[str] | str | None:
    """The body's `intent` as given (a list of metric names or the comma-separated CLI
    form; None: the scenario's), checked by `jobs.plan_request`."""
    v = body.get("intent")
    if isinstance(v, list):
        if not all(isinstance(m, str) for m in v):
            raise InputError("intent", "expected a list of metric names")
        return list(v)
    if v is not None and not isinstance(v, str):
        raise InputError("intent", f"expected a list of metric names, got {json.dumps(v)[:40]}")
    return v


# --- describe ------------------------------------------------------------------------
def stage_names() -> dict[str, list[str]]:

    return {"reasoners": sorted(REASONERS), "waypointers": sorted(WAYPOINTERS)}


def _keep_out(part: Any) -> dict[str, Any] | None:
    """A domain's part inside the keep-out zone (`safety.start.DomainOverlap`) as JSON."""
    return None if part is None else {**part.to_dict(), "text": part.describe()}


def describe(body: dict[str, Any]) -> dict[str, Any]:
    """What an operator may choose for a scenario: the domains (Table 1 boxes), x0's domain
    and distance, the behaviours, the admissible sequences of the scenario's mission from
    x0's domain with their duration windows and t_f ranges (Table 3, phase windows), the
    stages and the export formats."""
    body = _obj(body, "body")
    _known_keys(body, ("scenario",))
    sc = scenario_of(body) if "scenario" in body else scenario_of({"scenario": "default"})
    scale = domain_scale(sc.r_koz_m)
    name, nearest, dist = domain_of(sc.x0_roe_m, X0_TOL_M, scale)
    overlaps = scenario_domain_overlaps(sc)  # the part of each box inside the zone
    ctx = ScenarioContext.of(sc)
    seqs = []
    if name is not None:
        for spec in ctx.sequences(name):
            lo, hi = ctx.tf_range_s(spec)
            seqs.append({"b_seq": list(spec.b_seq), "domains": list(spec.domains),
                         "mission": spec.mission, "windows_steps":
                         [list(w) for w in ctx.windows(spec)],
                         "tf_min_s": lo, "tf_max_s": hi})
    return {
        "scenario": dump(sc),
        "x0": {"domain": name, "nearest": nearest, "distance_m": float(dist),
               "tol_m": X0_TOL_M,
               "distances_m": dict(zip(boxes(scale),
                                       map(float, distances(sc.x0_roe_m, scale)),
                                       strict=True))},
        "domains": [{"name": b.name, "dlambda_m": list(b.dlambda_m), "ei_m": list(b.ei_m),
                     "safe": b.safe, "keep_out": _keep_out(overlaps[b.name])}
                    for b in boxes(scale).values()],
        "domain_scale": scale,
        "behaviors": [{"name": k, "id": v} for k, v in BEHAVIOR_IDS.items()],
        "missions": list(MISSIONS), "metrics": list(METRICS),
        "chief_period_s": ctx.period_s, "sequences": seqs,
        "stages": stage_names(), "search_default": default_search(),
        "search_max": MAX_SEARCH, "mc_default": default_mc(), "mc_max": MAX_MC,
        "export_formats": list(EXPORTERS),
        "export_parts": {k: list(v[1]) for k, v in EXPORTERS.items()},
    }


# --- plan, solve, verify ----------------------------------------------------------------
def warm_up(reasoner: str = DEFAULT_STAGE, waypointer: str = DEFAULT_STAGE) -> None:
    """Load the default stages in this process (the pool's initializer)."""
    reasoner_stage(reasoner, 0)
    waypointer_stage(waypointer, 0)


def _behaviors_of(body: dict[str, Any]) -> list[str] | None:
    """The body's `behaviors` (a list of names or the comma-separated CLI form)."""
    beh = body.get("behaviors")
    if beh is None:
        return None
    if isinstance(beh, str):

        beh = parse_behaviors(beh)
    if not isinstance(beh, list) or not beh or not all(isinstance(b, str) for b in beh):
        raise InputError("behaviors", "expected a non-empty list of behaviour names")
    return beh


def default_search() -> int:
    """The CLI's default `plan --search` K (one number for both front ends)."""
    return DEFAULT_SEARCH


def default_mc() -> int:
    """Monte Carlo draws per burn of a plan's safety report (`jobs.plan.DEFAULT_MC`)."""
    return int(DEFAULT_MC)


def decision_of(decision: Any) -> dict[str, Any]:
    """The decision stage's answer beside candidates.json: the checked reason, the choice
    in both observation readings and the order of the page's table (the chosen first, then
    the strict lexicographic order of the intent, non-converged last by rank; as the
    CLI's table)."""
    return {"reason": decision.reason, "chosen": decision.chosen,
            "chosen_paper": decision.chosen_paper, "attempt": decision.attempt,
            "answers": decision.answers, "order": decision.display_order(),
            "timings_s": dict(decision.timings_s)}


def drift_fan(report: SafetyReport) -> dict[str, Any]:
    """The drift arcs of a safety report (`safety.report.DriftArcs`: truth if computed,
    else the linear model), thinned to every FAN_STRIDE-th sample, for the page; what the
    report's numbers were computed on, not a separate propagation."""
    arcs = report.arcs
    rtn = arcs.rtn_m
    idx = np.unique(np.r_[np.arange(0, rtn.shape[1], FAN_STRIDE), rtn.shape[1] - 1])
    return {"source": arcs.source, "tau_s": np.asarray(arcs.tau_s)[idx].tolist(),
            "kinds": list(arcs.kinds), "nodes": [int(j) for j in arcs.nodes],
            "rtn_m": np.round(rtn[:, idx], FAN_DECIMALS).tolist()}


def safety_answer(report: SafetyReport) -> tuple[dict[str, Any], dict[str, Any]]:
    """(intentguide.safety/1 report as strict JSON, its drift fan) of a safety report."""
    return json_safe(report.to_json()), drift_fan(report)


def safety_of(traj: Trajectory, mc: int, seed: int, mc_method: str = MC_METHOD_DEFAULT
              ) -> tuple[dict[str, Any], dict[str, Any]]:
    """`safety_answer` of a posted trajectory over its scenario's drift horizon
    (`scp.certify.trajectory_safety`, seeded Monte Carlo of mc draws propagated by
    mc_method; the truth drift computed once, `scp.verify.plan_truth`, as the plan job and
    `intentguide verify` do)."""
    traj.check_grid()
    return safety_answer(trajectory_safety(traj, mc=mc, seed=seed, shared=plan_truth(traj),
                                           mc_method=mc_method))


def views_of(traj: Trajectory) -> dict[str, Any]:
    """What the page plots beside the trajectory's nodes: the densified RTN positions
    between the nodes (linear model, `plotting.dense_rtn`) and the waypoint nodes."""
    t, p = dense_rtn(traj)
    return {"t_s": t.tolist(), "rtn_m": p.tolist(), "waypoint_nodes": traj.waypoint_nodes}


def _dump(model: Any) -> dict[str, Any]:

    return dump(model)


def _solver_options(body: dict[str, Any]) -> dict[str, Any]:
    """The solver options of a plan or solve body, as `jobs` takes them."""
    out: dict[str, Any] = {}
    for k in ("safety_model", "waypoint_regions"):
        if k in body:
            if not isinstance(body[k], str):
                raise InputError(k, f"expected a string, got {type(body[k]).__name__}")
            out[k] = body[k]
    out["missed_burn_safe"] = _bool(body, "missed_burn_safe", False)
    return out


def _views(traj: Trajectory, safety: SafetyReport | None) -> tuple[Any, dict[str, Any]]:
    """(the safety report as strict JSON or None, the page's views of the trajectory)."""
    report, fan = safety_answer(safety) if safety is not None else (None, None)
    return report, {**views_of(traj), "drift_fan": fan}


def plan(body: dict[str, Any]) -> dict[str, Any]:
    """The plan job (`jobs.plan`) of a body: the CLI's `plan` with the same defaults, the
    operator's overrides (`behaviors` or `plan`, `waypoints`: then the one candidate), the
    verification and the safety report (`mc` draws seeded by `seed`). Bad input is an
    InputError before anything is solved; a plan that did not converge carries its status
    and diagnosis and `metrics` null."""
    body = _obj(body, "body")
    _known_keys(body, ("scenario", "intent", "reasoning", "waypointer", "seed", "behaviors",
                       "plan", "waypoints", "search", "verify", "safety", "mc", "mc_method",
                       *SOLVE_KEYS))
    sc = scenario_of(body)

    order, wanted, understood = (request_intent(body["intent"], sc) if isinstance(
        body.get("intent"), dict) else (intent_of(body), None, []))
    names = stage_names()
    if body.get("behaviors") is not None and body.get("plan") is not None:
        raise InputError("plan", "give either behaviors or a plan, not both")
    request = plan_request(
        sc, intent=order, wanted=wanted, understood=understood,
        reasoning=_choice(body, "reasoning", DEFAULT_STAGE, names["reasoners"]),
        waypointer=_choice(body, "waypointer", DEFAULT_STAGE, names["waypointers"]),
        behaviors=_behaviors_of(body),
        plan=parse_strict(body["plan"], Plan, "plan") if body.get("plan") is not None
        else None,
        waypoints=(parse_strict(body["waypoints"], Waypoints, "waypoints")
                   if body.get("waypoints") is not None else None),
        seed=_int(body, "seed", 0, 0, MAX_SEED),
        search=_int(body, "search", default_search(), 1, MAX_SEARCH),
        verify=_bool(body, "verify", True), safety=_bool(body, "safety", True),
        mc=_int(body, "mc", default_mc(), 0, MAX_MC), min_impulse_mps=min_impulse_of(body),
        mc_method=mc_method_of(body),
        **_solver_options(body))
    out = run_plan(request)
    safety, views = _views(out.trajectory, out.safety)
    traj = out.trajectory.to_json()
    return {"plan": _dump(out.result.plan), "waypoints": _dump(out.result.waypoints),
            "trajectory": traj,
            "candidates": json_safe(_dump(out.candidates_json())),
            "decision": json_safe(decision_of(out.result.decision)),
            "status": out.status, "diagnosis": out.diagnosis,
            "metrics": out.metrics, "verification": traj.get("verification"),
            "burns": traj["burn_plan"],
            "safety": safety, "views": views, "stages": out.stages, "search": out.search,
            "mc": request.mc if request.safety else 0, "mc_method": request.mc_method,
            "warnings": out.warnings, "intent": wanted.to_json() if wanted is not None else None,
            "understood": list(understood), "seed": request.seed, "wall_s": out.wall_s,
            "safety_wall_s": out.safety_wall_s}


def solve(body: dict[str, Any]) -> dict[str, Any]:
    """The solve job (`jobs.solve`) of a body: the SCP through given waypoints (checked
    against the plan when one is given, else each against the domain it names); with
    `safety` true also the safety report (`mc` draws, `seed`)."""
    body = _obj(body, "body")
    _known_keys(body, ("scenario", "plan", "waypoints", "verify", "safety", "mc", "seed",
                       "mc_method", *SOLVE_KEYS))
    sc = scenario_of(body)
    if body.get("waypoints") is None:
        raise InputError("waypoints", "is required (an intentguide.waypoints/1 object)")
    request = solve_request(
        sc, parse_strict(body["waypoints"], Waypoints, "waypoints"),
        parse_strict(body["plan"], Plan, "plan") if body.get("plan") is not None else None,
        verify=_bool(body, "verify", False), safety=_bool(body, "safety", False),
        mc=_int(body, "mc", default_mc(), 0, MAX_MC), seed=_int(body, "seed", 0, 0, MAX_SEED),
        min_impulse_mps=min_impulse_of(body),
        mc_method=mc_method_of(body),
        **_solver_options(body))
    out = run_solve(request)
    safety, views = _views(out.trajectory, out.safety)
    traj = out.trajectory.to_json()
    return {"trajectory": traj, "views": views, "status": out.status,
            "metrics": out.metrics, "verification": traj.get("verification"),
            "burns": traj["burn_plan"], "safety": safety,
            "mc": request.mc if request.safety else 0, "mc_method": request.mc_method,
            "seed": request.seed, "warnings": out.warnings, "solve_s": out.solve_s,
            "wall_s": out.wall_s}


def verification(traj: Trajectory, mc: int, seed: int) -> dict[str, Any]:
    """The independent verification of a posted trajectory (`scp.verify.verify`), strict
    JSON."""
    traj.check_grid()
    shared = plan_truth(traj)  # one truth drift, as the plan job's
    return json_safe(scp_verify.verify(traj, mc=mc, seed=seed, shared=shared).to_dict())


def trajectory_of(body: dict[str, Any]) -> Trajectory:
    """The body's `trajectory`, checked exactly as the CLI checks a trajectory file
    (`scp.trajectory.Trajectory.from_json`: schema, scenario, array shapes)."""
    if "trajectory" not in body:
        raise InputError("trajectory", "is required (an intentguide.trajectory/1 object)")
    return Trajectory.from_json(body["trajectory"])


def verify(body: dict[str, Any]) -> dict[str, Any]:
    """Independent verification of a posted trajectory (the CLI's `verify --mc M --seed S`)."""
    t0 = time.perf_counter()
    body = _obj(body, "body")
    _known_keys(body, ("trajectory", "mc", "seed"))
    mc = _int(body, "mc", 0, 0, MAX_MC)
    seed = _int(body, "seed", 0, 0, MAX_SEED)
    traj = trajectory_of(body)
    out = verification(traj, mc, seed)
    out["mc"], out["seed"], out["wall_s"] = mc, seed, time.perf_counter() - t0
    return out


def safety(body: dict[str, Any]) -> dict[str, Any]:
    """The safety report of a posted trajectory (the CLI's safety.json:
    `scp.certify.trajectory_safety`, `mc` draws per burn seeded by `seed`, propagated by
    `mc_method`, the CLI's `verify --mc-method`) and its fan."""
    t0 = time.perf_counter()
    body = _obj(body, "body")
    _known_keys(body, ("trajectory", "mc", "seed", "mc_method"))
    mc = _int(body, "mc", default_mc(), 0, MAX_MC)
    seed = _int(body, "seed", 0, 0, MAX_SEED)
    method = mc_method_of(body)
    traj = trajectory_of(body)
    report, fan = safety_of(traj, mc, seed, method)
    return {"safety": report, "drift_fan": fan, "mc": mc, "seed": seed, "mc_method": method,
            "wall_s": time.perf_counter() - t0}


# --- export ----------------------------------------------------------------------------
def _export_json(traj: Trajectory, part: str, opts: dict[str, Any]) -> str:
    return json.dumps(traj.to_json(), indent=1, allow_nan=False) + "\n"


def _export_oem(traj: Trajectory, part: str, opts: dict[str, Any]) -> str:

    return oem_kvn(ephemeris_of(traj, opts["samples_per_step"], opts["plan"]), part,
                   opts["notes"])


def _export_oem_xml(traj: Trajectory, part: str, opts: dict[str, Any]) -> str:

    return oem_xml(ephemeris_of(traj, opts["samples_per_step"], opts["plan"]), part,
                   opts["notes"])


def _export_csv(traj: Trajectory, part: str, opts: dict[str, Any]) -> str:

    write = relative_csv if part == "states" else burns_csv
    return write(traj, opts["notes"], opts["plan"])


def _export_opm(traj: Trajectory, part: str, opts: dict[str, Any]) -> str:

    return opm_kvn(ephemeris_of(traj, opts["samples_per_step"], opts["plan"]),
                   opts["mass_kg"], opts["isp_s"], opts["notes"])


Writer = Callable[["Trajectory", str, dict[str, Any]], str]
Exporter = tuple[str, tuple[str, ...], str, Writer]
EXPORTERS: dict[str, Exporter] = {
    "json": ("application/json", ("trajectory",), "json", _export_json),
    "oem": ("text/plain", ("deputy", "chief"), "oem", _export_oem),
    "oem-xml": ("application/xml", ("deputy", "chief"), "xml", _export_oem_xml),
    "csv": ("text/csv", ("states", "burns"), "csv", _export_csv),
    "burns-csv": ("text/csv", ("burns",), "csv", _export_csv),
    "opm": ("text/plain", ("maneuvers",), "opm", _export_opm),
}
"""Export formats: name -> (media type, parts (the first the default), suffix, writer),
the CLI's `export --format` (the `export` package) plus the trajectory JSON itself. The
CLI writes a format's second part beside --out (the chief's OEM, the burns CSV); the API
answers one file per request, chosen by `part`."""
AS_IS_FORMATS = ("json",)
"""Formats written whatever the trajectory's status (the JSON carries its own status and
verification); the others only for a valid plan or on request (`export.validity`)."""


def _positive(body: dict[str, Any], key: str, default: float) -> float:
    v = body.get(key, default)
    if isinstance(v, bool) or not isinstance(v, int | float) or not v > 0:
        raise InputError(key, f"must be a positive number (got {json.dumps(v)[:40]})")
    return float(v)


def export(body: dict[str, Any]) -> tuple[bytes, str, str]:
    """(file bytes, media type, file name) of a posted trajectory in `format` (and `part`);
    OEM and OPM take absolute times from the scenario's epoch_utc (required). A trajectory
    that is not a valid plan raises `export.ExportRefused` unless `allow_unverified`, and
    is then marked in the file (`export.validity`; the JSON format is written as it is)."""
    body = _obj(body, "body")
    _known_keys(body, ("trajectory", "format", "part", "samples_per_step", "mass_kg",
                       "isp_s", "allow_unverified", "min_impulse_mps"))
    fmt = _choice(body, "format", "json", EXPORTERS)
    media, parts, suffix, write = EXPORTERS[fmt]
    part = body.get("part", parts[0])
    if not isinstance(part, str) or part not in parts:
        raise InputError("part", f"unknown part {part!r} of {fmt} (expected one of "
                         f"{', '.join(parts)})")
    opts: dict[str, Any] = {
        "samples_per_step": _int(body, "samples_per_step", DEFAULT_SAMPLES_PER_STEP, 1,
                                 MAX_SAMPLES_PER_STEP),
        "mass_kg": _positive(body, "mass_kg", DEFAULT_MASS_KG),
        "isp_s": _positive(body, "isp_s", DEFAULT_ISP_S)}
    allow = _bool(body, "allow_unverified", False)
    traj = trajectory_of(body)
    if fmt not in AS_IS_FORMATS:  # the burn plan every other format flies (scp.burns)
        opts["plan"] = burn_plan(traj, min_impulse_of(body, traj.min_impulse_mps))
    opts["notes"] = [] if fmt in AS_IS_FORMATS else export_notes(traj, allow, opts["plan"])
    name = "trajectory" if part == parts[0] else f"trajectory.{part}"
    return write(traj, part, opts).encode(), media, f"{name}.{suffix}"


def finite_json(text: bytes) -> Any:
    """Decode a request body as the files are read (`schemas.loads_json`: no repeated key,
    at most MAX_JSON_DEPTH levels); NaN and Infinity are refused (strict JSON)."""
    def _refuse(name: str) -> float:
        raise InputError("body", f"{name} is not a JSON number (use finite numbers)")

    try:
        decoded = text.decode("utf-8")
    except UnicodeDecodeError:
        raise InputError("body", "is not UTF-8 JSON") from None
    return loads_json(decoded, "body", "the body", root="", parse_constant=_refuse)

