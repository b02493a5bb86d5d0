"""Verb `plan`: the intent-to-trajectory pipeline with operator overrides.

Everything is read and checked (scenario, intent, stage names, --behaviors / --plan,
--waypoints) and the stages run before the first file is written: bad input exits 2
with one line and leaves --out untouched."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

import typer

from ..errors import InputError
from ..limits import MAX_MC, MAX_SEARCH, MAX_WORKERS
from ..safety.draws import MC_DRAWS_PLAN
from ..vocab import BEHAVIOR_IDS
from .common import (
    DRIFT_ORBITS_OPTION,
    EXIT_CODES_HELP,
    MISSED_OPTION,
    REGIONS_OPTION,
    SAFETY_MODEL_OPTION,
    check_size,
    check_workers,
    command,
    console,
    with_drift_orbits,
)


def _fmt(v: Any, spec: str = ".4g") -> str:
    return "-" if v is None else format(v, spec) if isinstance(v, float) else str(v)


NOT_CONVERGED = "- (not converged)"
"""What the summary shows for a metric of a trajectory that did not converge."""


def metric_rows(m: dict[str, Any], converged: bool) -> list[tuple[str, str]]:
    """The metric rows of a summary; a run that did not converge shows no numbers (its
    iterate's fuel and reward are no results)."""
    if not converged:
        return [(k, NOT_CONVERGED) for k in ("fuel", "time", "observation", "safety margin",
                                              "reward")]
    return [
        ("fuel", f"{_fmt(m.get('fuel_mps'))} m/s"),
        ("time", f"{_fmt(m.get('time_s'), 'g')} s"),
        ("observation", f"{_fmt(m.get('observation'))} ({m.get('observation_steps', '-')} "
                        "steps)"),
        ("safety margin", f"{_fmt(m.get('safety_margin_m'))} m"),
        ("reward", _fmt(m.get("reward")))]


def summary_rows(result: Any) -> list[tuple[str, str]]:
    """(label, value) rows of the summary table of a PipelineResult."""
    plan, wps, sol = result.plan, result.waypoints, result.trajectory
    m = sol.metrics or {}
    ver = result.verification
    wp_text = "; ".join(f"{w.behavior} -> {w.domain} ({w.steps} steps)"
                        for w in wps.waypoints)
    if ver is None:
        ver_text = "skipped"
    elif ver.passed:
        ver_text = f"PASSED ({len(ver.checks)} checks)"
    else:
        bad = [c.name for c in ver.checks if not c.passed]
        ver_text = f"FAILED: {', '.join(bad)}"
    status = f"{sol.status} ({sol.iterations} iterations, {_fmt(sol.wall_s, '.2f')} s)"
    if sol.status != "converged" and sol.diagnosis:
        status += f": {sol.diagnosis}"
    return [
        ("behaviours", f"{', '.join(plan.b_seq)}  [{plan.source}]"),
        ("t_f", f"{plan.tf_s:g} s ({plan.tf_s / 3600:.2f} h, N = "
                f"{round(plan.tf_s / sol.scenario.dt_s)})"),
        ("reason", plan.reasoning or "-"),
        ("waypoints", f"{wp_text}  [{wps.source}]"),
        *metric_rows(m, sol.status == "converged"),
        ("status", status),
        ("verification", ver_text),
    ]


TOP_CANDIDATES = 5
"""Candidates shown in the terminal summary."""
DEFAULT_SEARCH = 8
"""Default `--search` K (docs/BENCHMARKS.md, "Decision latency")."""


def candidate_rows(decision: Any, top: int = TOP_CANDIDATES) -> list[list[str]]:
    """Rows of the candidates table: the chosen one first, then the others in the order
    of the selection (`pipeline.selection`), non-converged ones last by rank."""
    cands = decision.candidates()
    rows = []
    for i in decision.display_order()[:top]:
        c = cands[i]
        m = (c["metrics"] or {}) if c["status"] == "converged" else {}  # no fake results
        rows.append(["*" if i == decision.chosen else "", str(c["rank"]),
                     _fmt(c["score"], ".2f"), "-".join(str(BEHAVIOR_IDS[b]) for b in c["b_seq"]),
                     f"{c['tf_s'] / 3600:.2f}",
                     _fmt(m.get("fuel_mps")),
                     f"{_fmt(m.get('observation'), '.1f')} ({m.get('observation_steps', '-')})",
                     _fmt(m.get("safety_margin_m"), ".1f"), c["status"]])
    return rows


def _print_candidates(decision: Any) -> None:
    from rich.markup import escape
    from rich.table import Table

    n = len(decision.candidates())
    table = Table(title=escape(f"candidates (top {min(n, TOP_CANDIDATES)} of {n} evaluated; "
                  "b_seq as Table-2 ids, t_f [h], fuel [m/s], R_o (steps), margin [m])"))
    for col in ("", "#", "score", "b_seq", "t_f", "fuel", "R_o (n)", "margin", "status"):
        table.add_column(col, no_wrap=True)
    for row in candidate_rows(decision):
        table.add_row(*(escape(v) for v in row))
    console.print(table)


def _print_summary(rows: list[tuple[str, str]]) -> None:
    from rich.markup import escape
    from rich.table import Table

    table = Table(title="plan", show_header=False)
    table.add_column("key", style="bold")
    table.add_column("value", overflow="fold")
    for k, v in rows:
        table.add_row(escape(k), escape(v))
    console.print(table)


RUN_FILES = ("plan.json", "waypoints.json", "trajectory.json", "candidates.json",
             "safety.json", "safety.png", "trajectory.png", "trajectory.html", "run.json")
"""The files a `plan` run writes (and, with --force, removes first from --out)."""


def check_plan_out(out: Path, force: bool) -> None:
    """--out is, or can be made, a writable folder; a non-empty one only with --force."""
    from .common import check_out_dir

    check_out_dir(out)
    if out.is_dir() and any(out.iterdir()) and not force:
        raise InputError("--out", f"folder {str(out)!r} is not empty (use --force to "
                         "replace a previous run's files)")


def clear_run_files(out: Path) -> None:
    """Remove an earlier run's own files (RUN_FILES and their temporary files) from out,
    so the folder never mixes two runs; anything else in it is kept."""
    if not out.is_dir():
        return
    for p in out.iterdir():
        tmp = p.name.startswith(".") and p.name.endswith(".tmp")
        if p.is_file() and (p.name in RUN_FILES or tmp):
            p.unlink()


def search_note(search: int, result: Any) -> str | None:
    """The line printed when --search K asked for more proposals than the scenario has
    admissible answers (the decision stage evaluated them all); None otherwise."""
    if result.plan_source != "reasoner" or result.waypoints_source != "waypointer":
        return None  # an override: the one candidate, no search
    n = len(result.decision.proposals)
    if n >= search:
        return None
    answers = result.decision.answers
    what = (f"the scenario has {answers} admissible answers" if answers is not None
            else f"the reasoner found {n} distinct admissible plans")
    return f"note: --search {search} clipped to {n}: {what}"


def plan_exit_code(result: Any) -> int:
    """0 converged and (where run) verified, else 3 (interfaces.md "Exit codes")."""
    from .common import EXIT_NOT_CONVERGED, EXIT_OK

    ver = result.verification
    ok = result.status == "converged" and (ver is None or ver.passed)
    return EXIT_OK if ok else EXIT_NOT_CONVERGED


def _certify_and_draw(result: Any, figures: Any, verify: bool, mc: int, seed: int,
                      html: bool) -> tuple[Any, dict[str, Any], dict[str, Any],
                                           list[tuple[str, str]], str | None,
                                           tuple[bytes, bytes]]:
    """The verification and the safety report of a pipeline result, with both figures
    drawn by the `Background` process `figures` beside them: (result with its
    verification, trajectory JSON, safety report, summary rows, HTML page or None, PNGs)."""
    from dataclasses import replace

    from ..pipeline.run import verify_measured
    from ..plotting import trajectory_png
    from ..safety.figure import safety_png
    from ..scp.certify import solution_safety
    from ..scp.verify import plan_truth

    traj = result.trajectory.to_json()  # the file's JSON, made here only
    traj_png = figures.submit(trajectory_png, traj)  # the figure needs no verification
    sol = result.trajectory.solution
    shared = plan_truth(sol.scenario, sol.t_s, sol.roe_m, sol.dv_rtn_mps)  # one truth drift
    if verify:
        result = replace(result, verification=verify_measured(result.trajectory,
                                                              shared=shared))
    safety = solution_safety(sol, mc=mc, seed=seed, shared=shared)
    safety_fig = figures.submit(safety_png, safety)
    if result.verification is not None:
        traj = {**traj, "verification": result.verification.to_dict()}
    rows = summary_rows(result)
    rows.append(("guarantee", str(safety["guarantee"])))
    page = None
    if html:
        from ..pipeline.html import trajectory_html

        page = trajectory_html(traj, rows)
    pngs = traj_png.result(), safety_fig.result()  # a failed figure fails before writing
    return result, traj, safety, rows, page, pngs


@command("plan", epilog=EXIT_CODES_HELP)
def plan_cmd(
    scenario: str = typer.Option(..., "--scenario", help="scenario JSON file, or 'default'"),
    intent: str | None = typer.Option(None, "--intent", help="priorities, most important "
                                      "first, e.g. fuel,time,observation,safety_margin "
                                      "(default: the scenario's intent)"),
    reasoning: str = typer.Option("neural", "--reasoning",
                                  help="reasoning stage: neural (shipped model) | heuristic"),
    waypointer: str = typer.Option("neural", "--waypointer",
                                   help="waypoint stage: neural (shipped model) | heuristic"),
    behaviors: str | None = typer.Option(None, "--behaviors", help="operator override of "
                                         "the reasoner: b1,b2,... (t_f at the midpoint of "
                                         "the admissible range)"),
    plan: Path | None = typer.Option(None, "--plan", help="operator override of the "
                                     "reasoner: a plan JSON file"),
    waypoints: Path | None = typer.Option(None, "--waypoints", help="operator override of "
                                          "the waypointer: a waypoints JSON file"),
    out: Path = typer.Option(..., "--out", help="output directory (empty, or --force)"),
    force: bool = typer.Option(False, "--force", help="write into a non-empty --out: the "
                               "previous run's files there are removed first"),
    seed: int = typer.Option(0, "--seed", help="seed of the heuristic stages and of the "
                             "Monte Carlo draws"),
    html: bool = typer.Option(False, "--html", help="also write an interactive "
                              "trajectory.html"),
    verify: bool = typer.Option(True, "--verify/--no-verify",
                                help="independent verification of the trajectory"),
    search: int = typer.Option(DEFAULT_SEARCH, "--search", help="proposals evaluated, at most "
                               f"{MAX_SEARCH}; the strict lexicographic best for the intent "
                               "is chosen (1 = the paper's single answer; not used with "
                               "--behaviors, --plan or --waypoints)"),
    workers: int = typer.Option(1, "--workers", help="processes evaluating the proposals, "
                                f"at most {MAX_WORKERS}"),
    drift_orbits: float | None = DRIFT_ORBITS_OPTION,
    safety_model: str = SAFETY_MODEL_OPTION,
    waypoint_regions: str | None = REGIONS_OPTION,
    missed_burn_safe: bool = MISSED_OPTION,
    mc: int = typer.Option(MC_DRAWS_PLAN, "--mc", help="Monte Carlo draws per burn of the "
                           "navigation and execution errors in safety.json (0 = none, at "
                           f"most {MAX_MC})"),
) -> None:
    """Intent -> plan -> waypoints -> safe trajectory. Writes plan.json, waypoints.json,
    trajectory.json, candidates.json, safety.json, safety.png, trajectory.png and run.json
    into --out and prints a summary with the passive-safety guarantee.

    A run that does not converge (or fails verification) still writes its files, with its
    status, and exits 3."""
    from ..pipeline import (
        SCPStageSolver,
        make_reasoner,
        make_waypointer,
        parse_behaviors,
        parse_intent,
        plan_from_behaviors,
        run_pipeline,
    )
    from ..pipeline.record import run_record
    from ..scenario.inputs import load_scenario
    from ..schemas import Plan, Waypoints, read_model, write_json_atomic
    from ..scp.certify import write_safety
    from ..scp.solver import operator_settings

    check_plan_out(out, force)
    sc = with_drift_orbits(load_scenario(scenario), drift_orbits)
    prio = parse_intent(intent, sc)
    if seed < 0:
        raise InputError("--seed", f"must be a non-negative integer (got {seed})")
    check_size("--search", search, MAX_SEARCH, "proposals")
    check_workers(workers)
    check_size("--mc", mc, MAX_MC, "draws per burn", zero_ok=True)
    reasoner = make_reasoner(reasoning, seed)
    wpt = make_waypointer(waypointer, seed)
    if behaviors is not None and plan is not None:
        raise InputError("--plan", "give either --behaviors or --plan, not both")
    plan_override = None
    if behaviors is not None:
        plan_override = plan_from_behaviors(sc, parse_behaviors(behaviors))
    elif plan is not None:
        plan_override = read_model(plan, Plan, "plan")
    wps_override = read_model(waypoints, Waypoints, "waypoints") if waypoints else None

    from ..pipeline.run import check_start
    from ..plotting import warm_up
    from ..schemas import write_bytes_atomic
    from .background import Background

    check_start(sc)  # a start the stages refuse is bad input before anything is forked
    regions = waypoint_regions or ("none" if wps_override is not None else "learned")
    cfg = operator_settings(safety_model, regions, missed_burn_safe)
    with Background() as figures:  # forked now: it imports matplotlib during the decision
        figures.submit(warm_up)
        result = run_pipeline(sc, prio, reasoner, wpt, SCPStageSolver(cfg), plan_override,
                              wps_override, verify=False, search=search, workers=workers)
        result, traj, safety, rows, page, pngs = _certify_and_draw(result, figures, verify,
                                                                   mc, seed, html)
    files = {"plan": out / "plan.json", "waypoints": out / "waypoints.json",
             "trajectory": out / "trajectory.json", "candidates": out / "candidates.json",
             "safety": out / "safety.json", "safety_plot": out / "safety.png",
             "plot": out / "trajectory.png"}
    if html:
        files["html"] = out / "trajectory.html"
    files["run"] = out / "run.json"
    clear_run_files(out)
    write_bytes_atomic(files["plot"], pngs[0])
    write_safety(safety, out, png=pngs[1])
    if page is not None:
        write_bytes_atomic(files["html"], page.encode())
    write_json_atomic(files["plan"], result.plan)
    write_json_atomic(files["waypoints"], result.waypoints)
    write_json_atomic(files["trajectory"], traj)
    write_json_atomic(files["candidates"], result.decision.candidates_json())
    write_json_atomic(files["run"], run_record(
        argv=["intentguide", *sys.argv[1:]], scenario=scenario, intent=prio, seed=seed,
        reasoner=reasoner.name, waypointer=wpt.name, plan_override=plan_override,
        plan_from_behaviors=bool(behaviors), plan_file=plan, waypoints_override=wps_override,
        waypoints_file=waypoints, result=result, files=files, search=search, workers=workers,
        drift_orbits=sc.drift_orbits, mc=mc, models={
            "reasoner": (getattr(reasoner, "model_dir", None)
                         if plan_override is None else None),
            "waypointer": (getattr(wpt, "model_dir", None)
                           if wps_override is None else None)}))
    _print_summary(rows)
    _print_candidates(result.decision)
    note = search_note(search, result)
    if note is not None:
        print(note, file=sys.stderr)
    for line in result.ood_warnings():  # features outside the learned stages' training
        print(line, file=sys.stderr)
    for p in files.values():
        console.print(f"wrote {p}", markup=False)
    raise typer.Exit(code=plan_exit_code(result))
