"""One plan job for every front end: the CLI's files and the console API's answer carry the
same plan, waypoints, status, metrics (or their absence), warnings and candidates, for each
scenario input form, for an intent with observation first and for a plan that does not
converge (`intentguide.jobs`)."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from typer.testing import CliRunner

from intentguide.cli import app as cli_app
from intentguide.schemas import DEFAULT_CHIEF, default_scenario

pytest.importorskip("starlette")

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "tle_case.json"
X0 = [0.0, 180.0, 0.0, 50.0, 0.0, 50.0]
EPOCH = "2026-12-15T12:00:00Z"
OBSERVATION_FIRST = ["observation", "safety_margin", "fuel", "time"]
HEURISTIC = {"reasoning": "heuristic", "waypointer": "heuristic"}


@pytest.fixture(scope="module")
def client():
    from starlette.testclient import TestClient

    from intentguide.serve import ServeSettings, create_app

    s = ServeSettings(workers=1, preload=False)
    with TestClient(create_app(s), base_url=f"http://{s.host}:{s.port}",
                    raise_server_exceptions=False) as c:
        yield c


def _forms() -> dict[str, dict[str, Any]]:
    """Scenario files in the input forms of docs/FORMATS.md, all of the same start."""
    from intentguide.astro.roe import eci_to_oe, eci_to_rtn_relative
    from intentguide.astro.truth import initial_eci
    from intentguide.scenario.context import chief_elements

    c0, d0 = initial_eci(chief_elements(default_scenario()), np.asarray(X0))
    a, e, i, raan, argp, m = eci_to_oe(c0)
    rho, rho_dot = eci_to_rtn_relative(c0, d0)
    base = {"schema": "intentguide.scenario/1", "epoch_utc": EPOCH, "r_koz_m": 30.0,
            "beta": 1.0, "mission": "circumnavigation",
            "intent": ["safety_margin", "fuel", "time", "observation"]}
    eci = {"form": "eci", "r_m": c0[:3].tolist(), "v_mps": c0[3:].tolist()}
    osc = {"form": "osculating", "a_m": a, "e": e, "i_deg": math.degrees(i),
           "raan_deg": math.degrees(raan), "argp_deg": math.degrees(argp),
           "mean_anomaly_deg": math.degrees(m)}
    return {
        "tle": json.loads(EXAMPLE.read_text()),
        "mean+rtn": {**base, "chief": {"form": "mean", **DEFAULT_CHIEF},
                     "deputy": {"form": "rtn", "r_m": rho.tolist(),
                                "v_mps": rho_dot.tolist()}},
        "eci+eci": {**base, "chief": eci,
                    "deputy": {"form": "eci", "r_m": d0[:3].tolist(),
                               "v_mps": d0[3:].tolist()}},
        "osculating+roe": {**base, "chief": osc, "deputy": {"form": "roe", "roe_m": X0}},
    }


def _both(tmp_path: Path, client: Any, scenario: dict[str, Any] | str,
          cli_args: list[str], body: dict[str, Any]) -> tuple[dict[str, Any], dict[str, Any]]:
    """(the CLI's outputs, the API's answer) of one request."""
    if isinstance(scenario, dict):
        spec = tmp_path / "scenario.json"
        spec.write_text(json.dumps(scenario))
    else:
        spec = Path(scenario)
    out = tmp_path / "run"
    res = CliRunner().invoke(cli_app, ["plan", "--scenario", str(spec), "--out", str(out),
                                       *cli_args, "--no-figures"], catch_exceptions=False)
    assert res.exit_code in (0, 3), res.stderr
    files = {k: json.loads((out / f"{k}.json").read_text())
             for k in ("plan", "waypoints", "trajectory", "candidates")}
    files["exit_code"] = res.exit_code
    files["warnings"] = [ln for ln in res.stderr.splitlines()
                         if ln.startswith(("warning:", "note:"))]
    posted = scenario if isinstance(scenario, dict) else json.loads(spec.read_text())
    r = client.post("/api/plan", json={"scenario": posted, **body})
    assert r.status_code == 200, r.text
    return files, r.json()


def _assert_same(cli: dict[str, Any], api: dict[str, Any]) -> None:
    assert api["plan"] == cli["plan"]
    assert api["waypoints"] == cli["waypoints"]
    assert api["candidates"] == cli["candidates"]
    assert api["status"] == cli["trajectory"]["status"] == api["trajectory"]["status"]
    assert api["metrics"] == cli["trajectory"]["metrics"] == api["trajectory"]["metrics"]
    # the CLI names an option by its flag, the API by its key (`search` -> --search)
    assert [w.replace("`search`", "--search") for w in api["warnings"]] == cli["warnings"]
    converged = api["status"] == "converged"
    assert (cli["exit_code"] == 0) == (converged and api["verification"]["passed"])
    for c in api["candidates"]["candidates"]:  # no fake results in any candidate row
        assert (c["metrics"] is None) == (c["status"] != "converged")
    if not converged:
        assert api["metrics"] is None and api["diagnosis"]


def test_tle_scenario_with_observation_first(tmp_path, client):
    """The shipped TLE example (which the API once refused), observation first."""
    cli, api = _both(tmp_path, client, str(EXAMPLE),
                     ["--intent", ",".join(OBSERVATION_FIRST), "--search", "3", "--mc", "20",
                      "--reasoning", "heuristic", "--waypointer", "heuristic"],
                     {"intent": OBSERVATION_FIRST, "search": 3, "mc": 20, **HEURISTIC})
    _assert_same(cli, api)
    assert api["status"] == "converged" and api["metrics"] is not None


def test_posted_tle_scenario_is_read_as_the_cli_reads_it(tmp_path, client):
    """`/api/describe` of the TLE example's content: the same canonical scenario as the
    CLI's `load_scenario` of the file."""
    from intentguide.scenario.inputs import load_scenario
    from intentguide.schemas import dump

    r = client.post("/api/describe", json={"scenario": json.loads(EXAMPLE.read_text())})
    assert r.status_code == 200, r.text
    assert r.json()["scenario"] == json.loads(json.dumps(dump(load_scenario(EXAMPLE))))


def test_a_plan_that_does_not_converge(tmp_path, client):
    """Pinned waypoints under the paper's row at 3 orbits are structurally infeasible: both
    front ends carry the status and its diagnosis, and no metrics."""
    sc = {**json.loads(json.dumps(_default_dict())), "drift_orbits": 3.0}
    cli, api = _both(tmp_path, client, sc,
                     ["--search", "2", "--mc", "20", "--safety-model", "paper",
                      "--waypoint-regions", "none", *_flags(HEURISTIC)],
                     {"search": 2, "mc": 20, "safety_model": "paper",
                      "waypoint_regions": "none", **HEURISTIC})
    _assert_same(cli, api)
    assert api["status"] != "converged" and cli["exit_code"] == 3
    assert "structurally infeasible" in api["diagnosis"]


def test_the_monte_carlo_method_reaches_both_safety_reports(tmp_path, client):
    """`plan --mc-method nonlinear` and the API's `"mc_method": "nonlinear"`: the same plan,
    and both safety reports integrate every draw (the same seeded entries and the method
    recorded); a bad method names its field in both."""
    sc = json.loads(json.dumps(_default_dict()))
    cli, api = _both(tmp_path, client, sc,
                     ["--search", "1", "--mc", "20", "--mc-method", "nonlinear",
                      *_flags(HEURISTIC)],
                     {"search": 1, "mc": 20, "mc_method": "nonlinear", **HEURISTIC})
    _assert_same(cli, api)
    file = json.loads((tmp_path / "run" / "safety.json").read_text())
    assert file["monte_carlo"]["method"] == api["safety"]["monte_carlo"]["method"] \
        == api["mc_method"] == "nonlinear"
    assert [e["monte_carlo"] for e in file["entries"]] == [
        e["monte_carlo"] for e in api["safety"]["entries"]]
    r = client.post("/api/plan", json={"scenario": sc, "mc_method": "exact", **HEURISTIC})
    assert r.status_code == 422 and "mc_method" in r.text
    res = CliRunner().invoke(cli_app, ["plan", "--scenario", "default", "--out",
                                       str(tmp_path / "bad"), "--mc-method", "exact"])
    assert res.exit_code == 2 and "--mc-method" in res.stderr


@pytest.mark.slow
@pytest.mark.parametrize("form", ["mean+rtn", "eci+eci", "osculating+roe"])
def test_every_scenario_form_with_the_shipped_stages(tmp_path, client, form):
    """Each input form, through the neural stages (their out-of-distribution warnings are
    in both front ends) at the default search; a search larger than the admissible
    answers is a note in both."""
    sc = _forms()[form]
    cli, api = _both(tmp_path, client, sc, ["--mc", "20"], {"mc": 20})
    _assert_same(cli, api)
    assert api["warnings"] == [w.replace("--search", "`search`") for w in cli["warnings"]]


def _default_dict() -> dict[str, Any]:
    from intentguide.schemas import dump

    return dump(default_scenario())


def _flags(opts: dict[str, str]) -> list[str]:
    return [x for k, v in opts.items() for x in (f"--{k}", v)]
