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
from ..jobs.plan import DEFAULT_MC, DEFAULT_SEARCH
from ..limits import MAX_MC, MAX_SEARCH, MAX_WORKERS
from ..vocab import BEHAVIOR_IDS
from .common import (
    EXIT_CODES_HELP,
    EXIT_NOT_CONVERGED,
    EXIT_OK,
    MC_METHOD_OPTION,
    SolveOptions,
    command,
    console,
    user_line,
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
def candidate_rows(decision: Any, top: int = TOP_CANDIDATES) -> list[list[str]]:
    """Rows of the candidates table: the chosen one first, then the others in the order
    of the selection (`decision.select`), non-converged ones last by rank."""
    rows = []
    for i in decision.display_order()[:top]:
        c = decision.candidates[i]
        m = c.metrics or {}  # None unless converged: no fake results
        rows.append(["*" if i == decision.chosen else "", str(c.rank),
                     _fmt(c.proposal.score, ".2f"),
                     "-".join(str(BEHAVIOR_IDS[b]) for b in c.plan.b_seq),
                     f"{c.plan.tf_s / 3600:.2f}",
                     _fmt(m.get("fuel_mps")),
                     f"{_fmt(m.get('observation'), '.1f')} ({m.get('observation_steps', '-')})",
                     _fmt(m.get("safety_margin_m"), ".1f"), c.status])
    return rows


CANDIDATE_COLUMNS = ("", "#", "logL", "seq", "t_f", "fuel", "R_o (n)", "margin", "status")
"""Columns of the terminal's candidates table (`candidates_caption` explains them)."""


def candidates_caption(decision: Any, top: int = TOP_CANDIDATES) -> str:
    """What the columns of the candidates table mean, with the behaviour ids it uses."""
    from ..vocab import BEHAVIOR_IDS

    cands = decision.candidates
    used = sorted({b for i in decision.display_order()[:top] for b in cands[i].plan.b_seq},
                  key=lambda b: BEHAVIOR_IDS[b])
    ids = ", ".join(f"{BEHAVIOR_IDS[b]} {b}" for b in used)
    return ("* = chosen; # = proposal rank (0 = the reasoner's first answer); logL = the "
            "reasoner's log-likelihood of the answer [nats] (- for the heuristic); "
            f"seq = the behaviours by id ({ids}); t_f [h]; fuel [m/s]; R_o = observation "
            "(closer to 0 is better) and its window n in steps; margin = distance beyond the "
            "keep-out "
            "zone [m]; a plan that did not converge shows no metrics")


def _print_candidates(decision: Any) -> None:
    from rich.markup import escape
    from rich.table import Table

    n = len(decision.candidates)
    table = Table(title=escape(f"candidates (top {min(n, TOP_CANDIDATES)} of {n} evaluated)"),
                  caption=escape(candidates_caption(decision)))
    for col in CANDIDATE_COLUMNS:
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


@command("plan", epilog=EXIT_CODES_HELP)
def plan_cmd(
    scenario: str = typer.Option(..., "--scenario", help="scenario JSON file, or 'default'"),
    intent: str | None = typer.Option(None, "--intent", help="priorities, most important "
                                      "first, e.g. fuel,time,observation,safety_margin "
                                      "(default: the scenario's intent)"),
    intent_file: str | None = typer.Option(None, "--intent-file", help="the intent as an "
                                           "intentguide.intent/1 file: priority, limits, "
                                           "tie bands, mission, rules"),
    intent_text: str | None = typer.Option(None, "--intent-text", help="the intent in "
                                           "words (see `intentguide intent`); what was "
                                           "understood is printed first"),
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
    figures: bool = typer.Option(True, "--figures/--no-figures", help="draw "
                                 "trajectory.png and safety.png (--no-figures: the files "
                                 "without the two figures, for scripts)"),
    verify: bool = typer.Option(True, "--verify/--no-verify",
                                help="independent verification of the trajectory"),
    search: int = typer.Option(DEFAULT_SEARCH, "--search", help="proposals evaluated, at most "
                               f"{MAX_SEARCH}; the strict lexicographic best for the intent "
                               "is chosen (1 = the paper's single answer; not used with "
                               "--behaviors, --plan or --waypoints)"),
    workers: int = typer.Option(1, "--workers", help="processes evaluating the proposals, "
                                f"at most {MAX_WORKERS}"),
    drift_orbits: float | None = SolveOptions.drift_orbits,
    safety_model: str = SolveOptions.safety_model,
    waypoint_regions: str | None = SolveOptions.waypoint_regions,
    missed_burn_safe: bool = SolveOptions.missed_burn_safe,
    mc: int = typer.Option(DEFAULT_MC, "--mc", help="Monte Carlo draws per burn of the "
                           "navigation and execution errors in safety.json (0 = none, at "
                           f"most {MAX_MC})"),
    mc_method: str = MC_METHOD_OPTION,
    min_impulse_mps: float | None = SolveOptions.min_impulse_mps,
) -> None:
    """Intent -> plan -> waypoints -> safe trajectory. Writes plan.json, waypoints.json,
    trajectory.json, candidates.json, safety.json, safety.png, trajectory.png and run.json
    into --out and prints a summary with the passive-safety guarantee (--no-figures: the
    same without the two PNGs).

    A run that does not converge (or fails verification) still writes its files, with its
    status, and exits 3."""
    from ..jobs import plan as run_plan
    from ..jobs import plan_request
    from ..pipeline import parse_behaviors
    from ..scenario.inputs import load_scenario
    from ..schemas import Plan, Waypoints, read_model, write_bytes_atomic, write_json_atomic
    from ..scp.certify import write_safety

    check_plan_out(out, force)
    sc = load_scenario(scenario)
    if sum(v is not None for v in (intent, intent_file, intent_text)) > 1:
        raise InputError("--intent", "give one of --intent, --intent-file, --intent-text")
    from ..intent.resolve import front_end_intent

    order, wanted, understood = front_end_intent(intent, intent_file, intent_text, sc)
    request = plan_request(
        sc, intent=order, wanted=wanted, understood=understood, reasoning=reasoning,
        waypointer=waypointer,
        behaviors=parse_behaviors(behaviors) if behaviors is not None else None,
        plan=read_model(plan, Plan, "plan") if plan is not None else None,
        waypoints=read_model(waypoints, Waypoints, "waypoints") if waypoints else None,
        seed=seed, search=search, workers=workers, verify=verify, mc=mc,
        drift_orbits=drift_orbits, safety_model=safety_model,
        waypoint_regions=waypoint_regions, missed_burn_safe=missed_burn_safe,
        min_impulse_mps=min_impulse_mps, mc_method=mc_method)
    if understood:  # the words as understood, before planning
        console.print("understood as:\n" + "\n".join(f"  {x}" for x in understood),
                      markup=False)
    outcome = run_plan(request, figures=figures)
    result, traj, safety = outcome.result, outcome.trajectory, outcome.safety
    assert safety is not None  # the CLI always writes safety.json
    files = {"plan": out / "plan.json", "waypoints": out / "waypoints.json",
             "trajectory": out / "trajectory.json", "candidates": out / "candidates.json",
             "safety": out / "safety.json"}
    if figures:
        files["safety_plot"], files["plot"] = out / "safety.png", out / "trajectory.png"
    if html:
        files["html"] = out / "trajectory.html"
    files["run"] = out / "run.json"
    rows = summary_rows(result)
    rows.append(("burns", outcome.burns.summary().removeprefix("burns: ")))
    rows.append(("guarantee", safety.guarantee))
    page = None
    if html:
        from ..pipeline.html import trajectory_html

        page = trajectory_html(traj, rows)

    clear_run_files(out)
    if figures:
        write_bytes_atomic(files["plot"], outcome.figures["trajectory"])
    write_safety(safety, out, figure=figures, png=outcome.figures.get("safety"))
    if page is not None:
        write_bytes_atomic(files["html"], page.encode())
    write_json_atomic(files["plan"], result.plan)
    write_json_atomic(files["waypoints"], result.waypoints)
    write_json_atomic(files["trajectory"], traj.to_json())
    write_json_atomic(files["candidates"], outcome.candidates_json())
    write_json_atomic(files["run"], outcome.run_record(
        ["intentguide", *sys.argv[1:]], scenario, files, plan_file=plan,
        waypoints_file=waypoints))
    _print_summary(rows)
    _print_candidates(result.decision)
    for line in outcome.warnings:  # the search note, features outside the training ranges
        print(user_line(line), file=sys.stderr)
    for p in files.values():
        console.print(f"wrote {p}", markup=False)
    raise typer.Exit(code=EXIT_OK if outcome.ok else EXIT_NOT_CONVERGED)
