"""The console's JSON API (`intentguide.serve`): every endpoint, its answers checked against
independent recomputation or the library called directly, its bad inputs (422 naming the
field as the CLI does), its size limit (413), its internal-error rule (500 with an id and
no traceback), the worker pool (health answers during a solve) and the server folder."""

from __future__ import annotations

import asyncio
import json
import logging
import math
import time

import numpy as np
import pytest

from intentguide.astro.constants import MU_M3PS2
from intentguide.limits import DEFAULT_SEARCH
from intentguide.pipeline import (
    HeuristicReasoner,
    HeuristicWaypointer,
    SCPStageSolver,
    run_pipeline,
)
from intentguide.scenario.context import ScenarioContext
from intentguide.scenario.missions import check_sequence
from intentguide.schemas import Trajectory, default_scenario, json_safe
from intentguide.scp.certify import MC_DRAWS_PLAN

JSON = {"Content-Type": "application/json"}

SEQ = ["drift_minus_v", "station_keeping", "drift_minus_v"]


# --- page and health -------------------------------------------------------------------
def test_page_and_its_files_are_local(client):
    from intentguide.serve.app import plotly_js_source

    page = client.get("/")
    assert page.status_code == 200 and page.headers["content-type"].startswith("text/html")
    assert '<script src="/vendor/plotly.min.js">' in page.text
    assert "http://" not in page.text and "https://" not in page.text  # no CDN
    js = client.get("/vendor/plotly.min.js")
    assert js.status_code == 200 and js.content == plotly_js_source().read_bytes()
    for name in ("console.js", "console.css"):
        assert client.get(f"/static/{name}").status_code == 200
    assert "https://" not in client.get("/static/console.js").text


def test_health(client):
    r = client.get("/api/health")
    assert r.status_code == 200
    data = r.json()
    assert data["status"] == "ok" and data["workers"] == 1
    assert data["ready"] is True  # no preload: nothing to wait for
    assert data["version"].startswith("intentguide ")


def test_health_ready_follows_the_preload(base_url):
    """`ready` is false while a preload no-op is pending, true once they are done; a real
    preloading server becomes ready."""
    import time
    from concurrent.futures import Future

    from starlette.testclient import TestClient

    from intentguide.serve import ServeSettings, create_app
    from intentguide.serve.app import Console

    con = Console(ServeSettings(workers=1, preload=True))
    con.pool = object()  # type: ignore[assignment]
    pending: Future = Future()
    con._warming = [pending]
    assert con.ready is False
    pending.set_result(None)
    assert con.ready is True
    with TestClient(create_app(ServeSettings(workers=1, preload=True)),
                    base_url=base_url) as c:
        t0 = time.monotonic()
        while not c.get("/api/health").json()["ready"]:
            assert time.monotonic() - t0 < 120, "the workers never became ready"
            time.sleep(0.2)


# --- describe --------------------------------------------------------------------------
def test_describe_default_scenario(client):
    d = client.get("/api/describe").json()
    assert d["x0"]["domain"] == "b" and d["x0"]["distance_m"] == 0.0
    assert d["x0"]["distances_m"]["a"] == pytest.approx(175.0)  # dlambda 180 vs box [-5, 5]
    assert [b["name"] for b in d["domains"]] == list("abcde")
    assert {b["name"]: b["dlambda_m"] for b in d["domains"]}["b"] == [100.0, 250.0]
    sc = default_scenario()
    # independent reference: Kepler period and the phase windows of dynamics.md in orbits
    period = 2 * math.pi * math.sqrt(sc.chief.a_m ** 3 / MU_M3PS2)
    assert d["chief_period_s"] == pytest.approx(period)
    windows_orbits = ((2, 5), (3, 5), (2, 5))  # circumnavigation
    lo = sum(math.ceil(a * period / sc.dt_s) for a, _ in windows_orbits)
    hi = min(100, sum(math.floor(b * period / sc.dt_s) for _, b in windows_orbits))
    assert len(d["sequences"]) == 4
    for s in d["sequences"]:
        assert s["domains"][0] == "b" and s["domains"][1] == "a"
        ctx = ScenarioContext.of(sc)
        check_sequence(s["b_seq"], sc.x0_roe_m, sc.mission, period_s=ctx.period_s,
                       dt_s=ctx.dt_s)  # admissible
        assert (s["tf_min_s"], s["tf_max_s"]) == (lo * sc.dt_s, hi * sc.dt_s)
    assert sorted(s["domains"][-1] for s in d["sequences"]) == list("bcde")
    assert d["export_formats"] == ["json", "oem", "oem-xml", "csv", "burns-csv", "opm"]
    assert d["export_parts"]["oem"] == ["deputy", "chief"]
    assert d["search_default"] == DEFAULT_SEARCH and d["mc_default"] == MC_DRAWS_PLAN
    assert {"heuristic", "neural"} <= set(d["stages"]["reasoners"])


def test_describe_posted_scenario(client, scenario_dict):
    scenario_dict["x0_roe_m"] = [0.0, 0.0, 0.0, 50.0, 0.0, 50.0]
    scenario_dict["mission"] = "flyby"
    d = client.post("/api/describe", json={"scenario": scenario_dict}).json()
    assert d["x0"]["domain"] == "a" and d["sequences"] == []  # flyby never starts in a
    scenario_dict["x0_roe_m"] = [0.0, 50.0, 0.0, 50.0, 0.0, 50.0]
    d = client.post("/api/describe", json={"scenario": scenario_dict}).json()
    assert d["x0"]["domain"] is None and d["x0"]["nearest"] in ("a", "b")
    assert d["x0"]["distance_m"] == pytest.approx(45.0)  # to b's dlambda edge at 100 m


@pytest.mark.parametrize(("mutate", "field"), [
    (lambda s: s["chief"].__setitem__("e", 1.5), "scenario.chief.e"),
    (lambda s: s["chief"].__setitem__("a_m", "7000000"), "scenario.chief.a_m"),
    (lambda s: s.__setitem__("r_koz_m", -1.0), "scenario.r_koz_m"),
    (lambda s: s.__setitem__("x0_roe_m", [0.0] * 5), "scenario.x0_roe_m"),
    (lambda s: s.__setitem__("mission", "docking"), "scenario.mission"),
    (lambda s: s.pop("chief"), "scenario.chief"),
])
def test_describe_bad_scenario(bad, scenario_dict, mutate, field):
    mutate(scenario_dict)
    bad("/api/describe", {"scenario": scenario_dict}, field)


def test_scenario_file_paths_are_refused(bad):
    msg = bad("/api/describe", {"scenario": "/etc/passwd"}, "scenario")
    assert "file paths are not accepted" in msg
    bad("/api/plan", {"scenario": "scenario.json"}, "scenario")


# --- plan ------------------------------------------------------------------------------
def _lexicographic_best(cands: list[dict], intent: list[str]) -> int:
    """Independent strict lexicographic choice (interfaces.md, Metrics: fuel and time lower
    is better, observation and margin higher; zero observation steps the worst
    observation), ties to the lowest index."""
    sense = {"fuel": ("fuel_mps", -1), "time": ("time_s", -1),
             "observation": ("observation", 1), "safety_margin": ("safety_margin_m", 1)}

    def key(i: int) -> tuple:
        m = cands[i]["metrics"]
        vals = []
        for name in intent:
            k, s = sense[name]
            obs_none = name == "observation" and m["observation_steps"] == 0
            vals.append(-math.inf if obs_none else s * m[k])
        return (*vals, -i)

    alive = [i for i, c in enumerate(cands) if c["status"] == "converged"]
    return max(alive, key=key)


def test_plan_matches_the_library_and_recomputed_metrics(planned, fast):
    assert set(planned) >= {"plan", "waypoints", "trajectory", "candidates", "safety",
                            "verification", "decision"}
    traj = planned["trajectory"]
    Trajectory.model_validate(traj)
    sc = default_scenario()
    direct = run_pipeline(sc, sc.intent, HeuristicReasoner(fast["seed"]),
                          HeuristicWaypointer(fast["seed"]), SCPStageSolver(),
                          verify=False, search=DEFAULT_SEARCH)
    assert planned["search"] == DEFAULT_SEARCH
    assert planned["plan"]["b_seq"] == direct.plan.b_seq
    assert planned["plan"]["tf_s"] == direct.plan.tf_s
    assert planned["waypoints"]["waypoints"] == [w.model_dump() for w in
                                                 direct.waypoints.waypoints]
    # metrics recomputed from the arrays (interfaces.md, Metrics)
    dv = np.asarray(traj["dv_rtn_mps"])
    n = len(traj["t_s"]) - 1
    assert traj["metrics"]["fuel_mps"] == pytest.approx(np.linalg.norm(dv, axis=1).sum())
    assert traj["metrics"]["time_s"] == pytest.approx(n * sc.dt_s)
    assert traj["metrics"]["time_s"] == pytest.approx(planned["plan"]["tf_s"])
    rng = np.linalg.norm(np.asarray(traj["rtn_m"]), axis=1)
    assert traj["metrics"]["safety_margin_m"] <= rng.min() - sc.r_koz_m + 1e-9
    # the densified view ends on the last node and passes through every node
    views = planned["views"]
    np.testing.assert_allclose(views["rtn_m"][-1], traj["rtn_m"][-1], atol=1e-9)
    assert views["waypoint_nodes"][-1] == n


def test_plan_candidates_are_the_decision_stages(planned):
    cand = planned["candidates"]
    intent = default_scenario().intent
    assert cand["schema"] == "intentguide.candidates/1" and cand["intent"] == intent
    cands = cand["candidates"]
    assert len(cands) == DEFAULT_SEARCH
    assert [c["rank"] for c in cands] == list(range(DEFAULT_SEARCH))
    # the choice recomputed from the candidates' own metrics, and it is the plan solved
    chosen = cand["chosen"]
    assert chosen == _lexicographic_best(cands, intent)
    c, traj = cands[chosen], planned["trajectory"]
    assert c["b_seq"] == planned["plan"]["b_seq"] and c["tf_s"] == planned["plan"]["tf_s"]
    assert c["status"] == traj["status"] and c["metrics"] == traj["metrics"]
    # the table's order: the chosen first, then lexicographic, every candidate once
    dec = planned["decision"]
    assert dec["chosen"] == chosen and dec["order"][0] == chosen
    assert sorted(dec["order"]) == list(range(DEFAULT_SEARCH))
    rest = [i for i in dec["order"][1:] if cands[i]["status"] == "converged"]
    for a, b in zip(rest, rest[1:], strict=False):
        assert _lexicographic_best([cands[a], cands[b]], intent) == 0
    assert dec["reason"] == planned["plan"]["reasoning"]
    assert planned["stages"] == {"reasoner": "heuristic", "waypointer": "heuristic",
                                 "solver": "scp"}
    v = planned["verification"]
    assert isinstance(v["passed"], bool)
    assert v["passed"] == all(ch["passed"] for ch in v["checks"])


def test_plan_safety_report(planned, fast):
    from intentguide.scp.certify import trajectory_safety
    from intentguide.scp.trajectory import Trajectory
    from intentguide.scp.verify import plan_truth

    rep = planned["safety"]
    assert rep["schema"] == "intentguide.safety/1" and rep["status"] == "converged"
    assert rep["monte_carlo"]["draws_per_burn"] == MC_DRAWS_PLAN == planned["mc"]
    assert rep["monte_carlo"]["seed"] == fast["seed"]
    assert rep["drift_orbits"] == default_scenario().drift_orbits
    assert rep["guarantee"].startswith("no keep-out violation for 1 orbit")
    # the library called directly, same draws and seed, the truth drift shared with the
    # verification as the plan job shares it: the same report
    traj = Trajectory.from_json(planned["trajectory"])
    direct = json.loads(json.dumps(json_safe(trajectory_safety(
        traj, mc=MC_DRAWS_PLAN, seed=fast["seed"], shared=plan_truth(traj)).to_json())))
    assert {k: v for k, v in rep.items() if k != "timing_s"} == \
        {k: v for k, v in direct.items() if k != "timing_s"}
    # the drift fan is the report's arcs: one per entry, starting at its node's epoch,
    # its closest approach (recomputed on the thinned samples) no closer than the
    # report's and within the sampling error of it
    fan = planned["views"]["drift_fan"]
    assert fan["source"] == "truth" and len(fan["kinds"]) == len(rep["entries"])
    assert fan["kinds"] == [e["kind"] for e in rep["entries"]]
    assert fan["nodes"] == [e["node"] for e in rep["entries"]]
    assert fan["tau_s"][0] == 0.0 and fan["tau_s"][-1] == pytest.approx(rep["drift_horizon_s"])
    arcs = np.asarray(fan["rtn_m"])
    axes = np.asarray(rep["keep_out"]["semi_axes_rtn_m"])
    d = np.sqrt(((arcs / axes) ** 2).sum(axis=-1)).min(axis=1)
    for e, d_fan in zip(rep["entries"], d, strict=True):
        d_rep = e["truth"]["min_distance_ratio"]
        assert d_rep - 1e-4 <= d_fan <= d_rep * 1.05 + 1e-3  # 1e-4: mm rounding


def test_plan_keep_out_ellipsoid_and_drift_horizon(client, fast, scenario_dict):
    scenario_dict["koz_semi_axes_rtn_m"] = [20.0, 40.0, 25.0]
    scenario_dict["drift_orbits"] = 2.0
    r = client.post("/api/plan", json={"scenario": scenario_dict, **fast, "search": 1,
                                       "mc": 50, "seed": 4})
    assert r.status_code == 200, r.text
    data = r.json()
    rep = data["safety"]
    assert rep["keep_out"]["semi_axes_rtn_m"] == [20.0, 40.0, 25.0]
    assert rep["drift_orbits"] == 2.0 and rep["monte_carlo"]["seed"] == 4
    assert rep["drift_horizon_s"] == pytest.approx(2 * ScenarioContext.of(
        default_scenario()).period_s)
    assert len(data["candidates"]["candidates"]) == 1 and data["search"] == 1
    # the same report from /api/safety on the returned trajectory
    s = client.post("/api/safety", json={"trajectory": data["trajectory"], "mc": 50,
                                         "seed": 4})
    assert s.status_code == 200, s.text
    again = s.json()
    rep.pop("timing_s")
    again["safety"].pop("timing_s")
    assert again["safety"] == rep
    assert again["drift_fan"] == data["views"]["drift_fan"]
    assert again["mc_method"] == rep["monte_carlo"]["method"] == "tangent"
    # every draw integrated: the same draws, the same entries, the method recorded
    s = client.post("/api/safety", json={"trajectory": data["trajectory"], "mc": 50,
                                         "seed": 4, "mc_method": "nonlinear"})
    assert s.status_code == 200, s.text
    full = s.json()["safety"]
    assert full["monte_carlo"]["method"] == "nonlinear"
    assert [e["monte_carlo"] for e in full["entries"]] == [e["monte_carlo"]
                                                           for e in rep["entries"]]


def test_safety_bad_input(bad, planned):
    traj = planned["trajectory"]
    bad("/api/safety", {}, "trajectory")
    bad("/api/safety", {"trajectory": traj, "mc": -1}, "mc")
    bad("/api/safety", {"trajectory": traj, "mc": 10**6}, "mc")
    bad("/api/safety", {"trajectory": traj, "mc_method": "exact"}, "mc_method")
    bad("/api/safety", {"trajectory": traj, "drift_orbits": 2}, "drift_orbits")
    broken = json.loads(json.dumps(traj))
    broken["scenario"]["drift_orbits"] = 33.0
    bad("/api/safety", {"trajectory": broken}, "trajectory.scenario.drift_orbits")


def test_non_convergence_is_a_status(client, fast):
    # seed 3: a heuristic plan whose waypoint 1, pinned, drifts into the keep-out zone + 3
    # sigma of the paper's row
    r = client.post("/api/plan", json={"scenario": "default", **fast, "seed": 3,
                                       "search": 1, "verify": False, "safety_model": "paper",
                                       "waypoint_regions": "none"})
    assert r.status_code == 200, r.text
    data = r.json()
    assert data["trajectory"]["status"] == "infeasible"
    (c,) = data["candidates"]["candidates"]
    assert c["status"] == "infeasible" and "infeasible" in c["diagnosis"]
    assert data["candidates"]["chosen"] is None and data["decision"]["order"] == [0]
    assert data["safety"]["guarantee"].startswith("no passive-safety guarantee")


def test_plan_with_intent_and_behaviour_override(client, fast):
    intent = ["fuel", "time", "observation", "safety_margin"]
    r = client.post("/api/plan", json={"scenario": "default", **fast, "intent": intent,
                                       "behaviors": SEQ, "verify": False, "safety": False})
    assert r.status_code == 200, r.text
    data = r.json()
    assert data["plan"]["b_seq"] == SEQ and data["plan"]["source"] == "operator"
    assert data["plan"]["tf_s"] == 67 * 900.0  # midpoint of the admissible 45-90 steps
    assert data["candidates"]["intent"] == intent and data["safety"] is None
    assert data["verification"] is None and data["search"] == 1
    assert data["stages"]["reasoner"] == "operator"
    # the CLI's comma-separated forms are accepted too
    r = client.post("/api/plan", json={"scenario": "default", **fast, "verify": False,
                                       "intent": ",".join(intent), "behaviors": ",".join(SEQ),
                                       "safety": False})
    assert r.json()["plan"] == data["plan"]


def test_plan_with_waypoints_override(client, planned):
    wps = json.loads(json.dumps(planned["waypoints"]))
    wps["waypoints"][0]["roe_m"][1] = 1.0  # domain a: dlambda in [-5, 5]
    r = client.post("/api/plan", json={"scenario": "default", "plan": planned["plan"],
                                       "waypoints": wps, "verify": False, "safety": False})
    assert r.status_code == 200, r.text
    data = r.json()
    assert data["trajectory"]["waypoints"]["waypoints"][0]["roe_m"][1] == 1.0
    assert data["stages"] == {"reasoner": "operator", "waypointer": "operator",
                              "solver": "scp"}


@pytest.mark.parametrize(("body", "field"), [
    ({}, "scenario"),
    ({"scenario": 3}, "scenario"),
    ({"scenario": "default", "intent": ["fuel"]}, "intent"),
    ({"scenario": "default", "intent": "fuel,time"}, "intent"),
    ({"scenario": "default", "intent": 5}, "intent"),
    ({"scenario": "default", "reasoning": "oracle"}, "reasoning"),
    ({"scenario": "default", "waypointer": 1}, "waypointer"),
    ({"scenario": "default", "seed": -1}, "seed"),
    ({"scenario": "default", "seed": "3"}, "seed"),
    ({"scenario": "default", "seed": True}, "seed"),
    ({"scenario": "default", "search": 0}, "search"),
    ({"scenario": "default", "search": 17}, "search"),
    ({"scenario": "default", "search": 2.0}, "search"),
    ({"scenario": "default", "mc": -1}, "mc"),
    ({"scenario": "default", "mc": 5001}, "mc"),
    ({"scenario": "default", "safety": 1}, "safety"),
    ({"scenario": "default", "verify": "yes"}, "verify"),
    ({"scenario": "default", "behaviors": ["drift_minus_v", "bogus"]}, "behaviors[1]"),
    ({"scenario": "default", "behaviors": ["station_keeping"]}, "behaviors[0]"),
    ({"scenario": "default", "behaviors": ["drift_minus_v"]}, "behaviors"),
    ({"scenario": "default", "behaviors": []}, "behaviors"),
    ({"scenario": "default", "behaviors": SEQ, "plan": {}}, "plan"),
    ({"scenario": "default", "plan": {"schema": "intentguide.plan/1", "tf_s": 900.0,
                                      "b_seq": ["x"]}}, "plan.b_seq[0]"),
    ({"scenario": "default", "plan": {"schema": "intentguide.plan/1", "tf_s": -1.0,
                                      "b_seq": SEQ}}, "plan.tf_s"),
    ({"scenario": "default", "plan": {"tf_s": 900.0, "b_seq": SEQ}}, "plan.schema"),
    ({"scenario": "default", "waypoints": {"schema": "intentguide.waypoints/1",
                                           "waypoints": []}}, "waypoints.waypoints"),
    ({"scenario": "default", "waypoints": {"waypoints": []}}, "waypoints.schema"),
    ({"scenario": "default", "trajectory": {}}, "trajectory"),
])
def test_plan_bad_input(bad, body, field, fast):
    bad("/api/plan", {**fast, **body} if "scenario" in body else body, field)


def test_plan_waypoints_off_their_box_are_solved_with_a_warning(client, planned, fast):
    wps = json.loads(json.dumps(planned["waypoints"]))
    wps["waypoints"][0]["roe_m"][1] = 80.0  # outside domain a: the operator's choice
    r = client.post("/api/plan", json={"scenario": "default", **fast, "plan": planned["plan"],
                                       "waypoints": wps, "verify": False, "safety": False})
    assert r.status_code == 200, r.text
    (w,) = r.json()["warnings"]
    assert "waypoints.waypoints[0].roe_m" in w and "from domain 'a'" in w
    assert r.json()["waypoints"]["waypoints"][0]["roe_m"][1] == 80.0


@pytest.mark.parametrize(("raw", "needle"), [
    (b'{"scenario": NaN}', "NaN"),
    (b'{"scenario": "default", "seed": Infinity}', "Infinity"),
    (b'{"scenario": ', "not valid JSON"),
    (b"\xff\xfe", "UTF-8"),
    (b"", "empty"),
    (b"[1, 2]", "JSON object"),
])
def test_body_must_be_a_finite_json_object(bad, raw, needle):
    assert needle in bad("/api/plan", raw, "body")


# --- solve, verify, export ---------------------------------------------------------------
def test_solve_reproduces_the_plans_trajectory(client, planned, fast):
    # pinned waypoints: the same problem, the same trajectory
    pinned = client.post("/api/plan", json={"scenario": "default", **fast,
                                            "waypoint_regions": "none"}).json()
    r = client.post("/api/solve", json={"scenario": "default", "plan": pinned["plan"],
                                        "waypoints": pinned["waypoints"]})
    assert r.status_code == 200, r.text
    traj = r.json()["trajectory"]
    assert traj["status"] == pinned["trajectory"]["status"]
    np.testing.assert_allclose(traj["roe_m"], pinned["trajectory"]["roe_m"], atol=1e-9)
    assert traj["metrics"]["fuel_mps"] == pytest.approx(
        pinned["trajectory"]["metrics"]["fuel_mps"], rel=1e-9)
    # moved waypoints (the default): a solve of the answer's waypoints passes through them
    r = client.post("/api/solve", json={"scenario": "default", "plan": planned["plan"],
                                        "waypoints": planned["waypoints"]})
    traj = r.json()["trajectory"]
    assert traj["status"] == planned["trajectory"]["status"] == "converged"
    nodes = np.cumsum([w["steps"] for w in planned["waypoints"]["waypoints"]])
    np.testing.assert_allclose(np.asarray(traj["roe_m"])[nodes],
                               np.asarray(planned["trajectory"]["roe_m"])[nodes], atol=1e-3)
    # without a plan, each waypoint is checked against the domain it names (CLI `solve`)
    r = client.post("/api/solve", json={"scenario": "default",
                                        "waypoints": planned["waypoints"]})
    assert r.status_code == 200, r.text


def test_solve_bad_input(bad, planned):
    bad("/api/solve", {"scenario": "default"}, "waypoints")
    wps = json.loads(json.dumps(planned["waypoints"]))
    wps["waypoints"][-1]["domain"] = "z"
    bad("/api/solve", {"scenario": "default", "waypoints": wps},
        "waypoints.waypoints[2].domain")
    wps = json.loads(json.dumps(planned["waypoints"]))
    wps["waypoints"][0]["steps"] = 0
    bad("/api/solve", {"scenario": "default", "waypoints": wps}, "waypoints.waypoints[0].steps")
    wps = json.loads(json.dumps(planned["waypoints"]))
    wps["dt_s"] = 60.0
    bad("/api/solve", {"scenario": "default", "plan": planned["plan"], "waypoints": wps},
        "waypoints.dt_s")


def test_verify_recomputes_the_checks(client, planned):
    traj = planned["trajectory"]
    r = client.post("/api/verify", json={"trajectory": traj})
    assert r.status_code == 200, r.text
    v = r.json()
    assert v["passed"] == planned["verification"]["passed"]
    assert [c["name"] for c in v["checks"]] == [c["name"] for c in
                                                planned["verification"]["checks"]]
    fuel = next(c for c in v["checks"] if c["name"].startswith("fuel recomputed"))
    assert fuel["passed"]
    # a trajectory whose impulses were tampered with fails the fuel recomputation
    tampered = json.loads(json.dumps(traj))
    tampered["metrics"]["fuel_mps"] += 1.0
    v = client.post("/api/verify", json={"trajectory": tampered}).json()
    assert not v["passed"]
    assert not next(c for c in v["checks"] if c["name"].startswith("fuel recomputed"))["passed"]


def test_verify_monte_carlo(client, planned):
    r = client.post("/api/verify", json={"trajectory": planned["trajectory"], "mc": 20,
                                         "seed": 5})
    assert r.status_code == 200, r.text
    v = r.json()
    assert v["mc"] == 20 and v["seed"] == 5
    assert len(v["checks"]) > len(planned["verification"]["checks"])  # the Monte Carlo check


def test_verify_bad_input(bad, planned):
    traj = planned["trajectory"]
    bad("/api/verify", {}, "trajectory")
    bad("/api/verify", {"trajectory": traj, "mc": -1}, "mc")
    bad("/api/verify", {"trajectory": traj, "mc": 10**9}, "mc")
    bad("/api/verify", {"trajectory": traj, "seed": 1.5}, "seed")
    broken = json.loads(json.dumps(traj))
    broken["roe_m"] = broken["roe_m"][:-1]
    bad("/api/verify", {"trajectory": broken}, "trajectory.roe_m")
    broken = json.loads(json.dumps(traj))
    broken["schema"] = "intentguide.plan/1"
    bad("/api/verify", {"trajectory": broken}, "trajectory.schema")
    broken = json.loads(json.dumps(traj))
    broken["scenario"]["chief"]["e"] = 2.0
    bad("/api/verify", {"trajectory": broken}, "trajectory.scenario.chief.e")


def test_export_json(client, planned):
    r = client.post("/api/export", json={"trajectory": planned["trajectory"],
                                         "format": "json"})
    assert r.status_code == 200
    assert r.headers["content-type"].startswith("application/json")
    assert 'filename="trajectory.json"' in r.headers["content-disposition"]
    assert json.loads(r.content) == planned["trajectory"]


EPOCH = "2026-12-15T12:00:00Z"


@pytest.fixture(scope="module")
def epoch_traj(planned):
    """The planned trajectory with an epoch (OEM and OPM need absolute times)."""
    traj = json.loads(json.dumps(planned["trajectory"]))
    traj["scenario"]["epoch_utc"] = EPOCH
    return traj


@pytest.mark.parametrize(("fmt", "part", "name"), [
    ("oem", "deputy", "trajectory.oem"), ("oem", "chief", "trajectory.chief.oem"),
    ("oem-xml", "deputy", "trajectory.xml")])
def test_export_oem_parses_and_matches_the_trajectory(client, epoch_traj, tmp_path, fmt,
                                                      part, name):
    from astropy.time import Time
    from oem import OrbitEphemerisMessage

    from intentguide.export import ephemeris_of, oem_kvn, oem_xml
    from intentguide.scp.trajectory import Trajectory

    r = client.post("/api/export", json={"trajectory": epoch_traj, "format": fmt,
                                         "part": part, "samples_per_step": 2})
    assert r.status_code == 200, r.text
    assert f'filename="{name}"' in r.headers["content-disposition"]
    write = oem_xml if fmt == "oem-xml" else oem_kvn  # the library called directly
    def body(text: str) -> list[str]:  # all but the creation time
        return [ln for ln in text.splitlines() if "CREATION_DATE" not in ln]

    assert body(r.text) == body(write(ephemeris_of(Trajectory.from_json(epoch_traj), 2), part))
    path = tmp_path / name
    path.write_bytes(r.content)
    t0 = Time(EPOCH.rstrip("Z"), scale="utc")
    states = [s for seg in OrbitEphemerisMessage.open(path).segments for s in seg.states]
    t = np.array([(s.epoch - t0).sec for s in states])
    tf = epoch_traj["t_s"][-1]
    assert t[0] == pytest.approx(0.0, abs=1e-5) and t[-1] == pytest.approx(tf, abs=1e-5)
    assert np.all(np.diff(t) >= 0.0)
    # altitude of every state: the chief's orbit (a, e) within the relative separation
    a, e = epoch_traj["scenario"]["chief"]["a_m"], epoch_traj["scenario"]["chief"]["e"]
    r_m = np.array([np.linalg.norm(s.position) for s in states]) * 1e3
    assert np.all(r_m > a * (1 - e) - 30e3) and np.all(r_m < a * (1 + e) + 30e3)


def test_export_deputy_minus_chief_is_the_relative_motion(client, epoch_traj, tmp_path):
    from oem import OrbitEphemerisMessage

    pos = {}
    for part in ("deputy", "chief"):
        r = client.post("/api/export", json={"trajectory": epoch_traj, "format": "oem",
                                             "part": part, "samples_per_step": 1})
        assert r.status_code == 200, r.text
        (tmp_path / part).write_bytes(r.content)
        states = [s for seg in OrbitEphemerisMessage.open(tmp_path / part).segments
                  for s in seg.states]
        by_epoch = {}
        for s in states:  # a burn splits segments: the later state at a shared epoch
            by_epoch[round(float(s.epoch.unix), 3)] = np.asarray(s.position) * 1e3
        pos[part] = [by_epoch[k] for k in sorted(by_epoch)]
    rng_truth = np.linalg.norm(np.array(pos["deputy"]) - np.array(pos["chief"]), axis=1)
    rng_linear = np.linalg.norm(np.asarray(epoch_traj["rtn_m"]), axis=1)
    assert rng_truth.shape == rng_linear.shape
    # truth vs the linear J2 model: meters per orbit of drift (docs/VALIDATION.md)
    np.testing.assert_allclose(rng_truth, rng_linear, atol=2.0)


def test_export_csv_and_opm(client, epoch_traj):
    r = client.post("/api/export", json={"trajectory": epoch_traj, "format": "csv"})
    assert r.status_code == 200 and r.headers["content-type"].startswith("text/csv")
    lines = [ln for ln in r.text.splitlines() if ln and not ln.startswith("#")]
    assert len(lines) == len(epoch_traj["t_s"]) + 1  # header + one row per node
    r = client.post("/api/export", json={"trajectory": epoch_traj, "format": "csv",
                                         "part": "burns"})
    assert r.status_code == 200
    assert 'filename="trajectory.burns.csv"' in r.headers["content-disposition"]
    r = client.post("/api/export", json={"trajectory": epoch_traj, "format": "opm"})
    assert r.status_code == 200 and 'filename="trajectory.opm"' in \
        r.headers["content-disposition"]
    # the burns of the burn plan: the impulses of at least the minimum impulse (scp.burns)
    n_burns = int((np.linalg.norm(np.asarray(epoch_traj["dv_rtn_mps"]), axis=1) >= 1e-6).sum())
    assert r.text.count("MAN_EPOCH_IGNITION") == n_burns == epoch_traj["burn_plan"]["n_burns"]
    assert n_burns > 0


def test_export_bad_input(bad, planned, epoch_traj):
    traj = planned["trajectory"]
    for fmt in ("oem", "oem-xml", "opm"):  # no epoch: the CLI's field and message
        assert "epoch_utc" in bad("/api/export", {"trajectory": traj, "format": fmt},
                                  "trajectory.scenario.epoch_utc")
    assert "expected one of" in bad("/api/export", {"trajectory": traj, "format": "pdf"},
                                    "format")
    bad("/api/export", {"trajectory": traj, "format": "csv", "part": "chief"}, "part")
    bad("/api/export", {"trajectory": epoch_traj, "format": "oem",
                        "samples_per_step": 0}, "samples_per_step")
    bad("/api/export", {"trajectory": epoch_traj, "format": "oem",
                        "samples_per_step": 10**6}, "samples_per_step")
    bad("/api/export", {"trajectory": epoch_traj, "format": "opm", "mass_kg": -1},
        "mass_kg")
    bad("/api/export", {"trajectory": epoch_traj, "format": "opm", "path": "/tmp/x"}, "path")
    bad("/api/export", {"format": "json"}, "trajectory")


def test_export_refuses_a_trajectory_that_is_not_a_valid_plan(client, planned, epoch_traj):
    """As the CLI: a trajectory that did not converge or failed verification is a 409
    naming the field, unless the request asks for it, and then the file says so; the JSON
    format is the trajectory itself, with its status. The plan's trajectory carries its
    verification record (what the export reads)."""
    assert planned["trajectory"]["verification"] == planned["verification"]
    assert planned["verification"]["passed"] is True
    failed = {**epoch_traj, "status": "max_iterations"}
    unverified = {**epoch_traj, "verification": {**planned["verification"], "passed": False}}
    for traj, field in ((failed, "trajectory.status"), (unverified, "trajectory.verification")):
        for fmt in ("oem", "oem-xml", "csv", "opm"):
            r = client.post("/api/export", json={"trajectory": traj, "format": fmt,
                                                 "samples_per_step": 1})
            assert r.status_code == 409, r.text
            data = r.json()
            assert set(data) == {"field", "error"} and data["field"] == field
            assert "allow_unverified" in data["error"] and "\n" not in data["error"]
            r = client.post("/api/export", json={"trajectory": traj, "format": fmt,
                                                 "samples_per_step": 1,
                                                 "allow_unverified": True})
            assert r.status_code == 200, r.text
            assert "WARNING: NOT A VALID PLAN" in "\n".join(r.text.splitlines()[:4])
        r = client.post("/api/export", json={"trajectory": traj, "format": "json"})
        assert r.status_code == 200 and json.loads(r.content) == traj
    js = client.get("/static/console.js").text  # the page's buttons follow the same rule
    assert 'const EXPORTABLE_STATUSES = ["converged", "propagated"];' in js
    from intentguide.export.validity import EXPORTABLE_STATUSES
    assert EXPORTABLE_STATUSES == ("converged", "propagated")


# --- limits, errors, concurrency ------------------------------------------------------------
def test_body_size_limit(base_url):
    from starlette.testclient import TestClient

    from intentguide.serve import ServeSettings, create_app

    app = create_app(ServeSettings(workers=1, preload=False, max_body_bytes=1000))
    big = json.dumps({"scenario": "default", "pad": "x" * 2000}).encode()

    def chunks():  # no Content-Length: the limit is enforced while reading
        for i in range(0, len(big), 100):
            yield big[i:i + 100]

    with TestClient(app, base_url=base_url) as c:
        for path in ("/api/plan", "/api/solve", "/api/verify", "/api/safety",
                     "/api/export", "/api/describe"):
            for content in (big, chunks()):
                r = c.post(path, content=content, headers=JSON)
                assert r.status_code == 413, (path, r.status_code)
                assert r.json()["field"] == "body" and "1000 bytes" in r.json()["error"]
        assert c.post("/api/describe", json={"scenario": "default"}).status_code == 200


# --- who may ask: content type, host, body form ----------------------------------------
POST_PATHS = ("/api/describe", "/api/plan", "/api/solve", "/api/verify", "/api/safety",
              "/api/export")


@pytest.mark.parametrize("content_type", [None, "text/plain", "text/plain; charset=utf-8",
                                          "application/x-www-form-urlencoded",
                                          "multipart/form-data; boundary=x"])
def test_a_body_not_declared_json_is_415(client, content_type):
    """What a page on another site can send without the browser asking first (no
    Content-Type, text/plain, a form) runs nothing: 415 naming Content-Type."""
    body = json.dumps({"scenario": "default"}).encode()
    headers = {} if content_type is None else {"Content-Type": content_type}
    for path in POST_PATHS:
        r = client.post(path, content=body, headers=headers)
        assert r.status_code == 415, (path, r.status_code, r.text)
        data = r.json()
        assert set(data) == {"field", "error"} and data["field"] == "Content-Type"
        assert "application/json" in data["error"]
    ok = client.post("/api/describe", content=body,
                     headers={"Content-Type": "application/json; charset=utf-8"})
    assert ok.status_code == 200, ok.text


def test_the_pages_requests_are_json():
    """Every request of the console goes through its one fetch helper, which declares its
    body as JSON."""
    from intentguide.serve.app import STATIC_DIR

    js = (STATIC_DIR / "console.js").read_text()
    assert js.count("fetch(") == 1
    helper = js[js.index("async function api("):js.index("fetch(")]
    assert 'headers: {"Content-Type": "application/json"}' in helper
    assert "body: JSON.stringify(body)" in helper


@pytest.mark.parametrize(("host", "status"), [
    ("127.0.0.1:8765", 200), ("localhost:8765", 200), ("LOCALHOST:8765", 200),
    ("[::1]:8765", 200), ("evil.example:8765", 400), ("evil.example", 400),
    ("127.0.0.1:9999", 400), ("127.0.0.1", 400), ("192.168.1.4:8765", 400)])
def test_host_header_must_name_the_bound_address(client, host, status):
    """DNS rebinding: a page whose own name resolves to 127.0.0.1 sends its name as Host;
    the server answers only its own address (localhost and 127.0.0.1 alike for a
    loopback bind) at its port, on every route."""
    for method, path in (("GET", "/"), ("GET", "/api/health"), ("GET", "/static/console.js"),
                         ("POST", "/api/describe")):
        r = client.request(method, path, headers={"Host": host, **JSON},
                           content=b'{"scenario": "default"}' if method == "POST" else None)
        assert r.status_code == status, (host, path, r.status_code, r.text)
        if status == 400:
            assert r.json()["field"] == "Host" and "not this server's address" in \
                r.json()["error"]


def test_allowed_hosts_of_other_binds():
    from starlette.testclient import TestClient

    from intentguide.serve import ServeSettings, create_app
    from intentguide.serve.app import allowed_hosts

    assert allowed_hosts("0.0.0.0", 8765) is None  # a wildcard bind cannot know its names
    assert allowed_hosts("192.168.1.4", 8000) == {"192.168.1.4:8000"}
    assert allowed_hosts("::1", 8765) == {"[::1]:8765", "localhost:8765", "127.0.0.1:8765"}
    assert "localhost" in allowed_hosts("localhost", 80)  # port 80 may be left out
    app = create_app(ServeSettings(host="192.168.1.4", port=8000, workers=1, preload=False))
    c = TestClient(app, base_url="http://192.168.1.4:8000")  # no lifespan: health only
    assert c.get("/api/health").status_code == 200
    assert c.get("/api/health", headers={"Host": "localhost:8000"}).status_code == 400


@pytest.mark.parametrize(("raw", "field", "needle"), [
    (b"[" * 100_000 + b"]" * 100_000, "body", "nested too deeply"),
    (b'{"scenario": "default", "pad": ' + b"[" * 200 + b"]" * 200 + b"}", "body",
     "nested too deeply"),
    (b'{"scenario": "default", "seed": 1, "seed": 2}', "seed", "appears twice"),
])
def test_deep_nesting_and_repeated_keys_are_422(bad, raw, field, needle):
    assert needle in bad("/api/plan", raw, field)


def test_file_objects_need_their_schema_and_unique_keys(bad, planned, scenario_dict):
    no_schema = {k: v for k, v in scenario_dict.items() if k != "schema"}
    assert "intentguide.scenario/1" in bad("/api/describe", {"scenario": no_schema},
                                          "scenario.schema")
    new_form = {**no_schema, "chief": {"form": "mean", **no_schema["chief"]}}
    bad("/api/describe", {"scenario": new_form}, "scenario.schema")
    for key, fmt in (("plan", "intentguide.plan/1"), ("waypoints", "intentguide.waypoints/1")):
        obj = {k: v for k, v in planned[key].items() if k != "schema"}
        body = {"scenario": "default", "plan": planned["plan"],
                "waypoints": planned["waypoints"], key: obj}
        assert fmt in bad("/api/solve", body, f"{key}.schema")
    traj = {k: v for k, v in planned["trajectory"].items() if k != "schema"}
    bad("/api/verify", {"trajectory": traj}, "trajectory.schema")
    text = json.dumps({"scenario": scenario_dict})
    dup = text.replace('"r_koz_m": 30.0', '"r_koz_m": 30.0, "r_koz_m": 40.0')
    assert dup != text
    bad("/api/describe", dup.encode(), "scenario.r_koz_m")


def test_internal_error_is_a_500_with_an_id(client, monkeypatch, caplog):
    from intentguide.serve import service

    def broken(body):
        raise RuntimeError("secret internal detail")

    monkeypatch.setattr(service, "describe", broken)
    with caplog.at_level(logging.ERROR, logger="intentguide.serve"):
        r = client.get("/api/describe")
    assert r.status_code == 500
    data = r.json()
    assert set(data) == {"error", "id"} and len(data["id"]) == 12
    assert "secret" not in r.text and "Traceback" not in r.text
    logged = [rec for rec in caplog.records if data["id"] in rec.getMessage()]
    assert logged and logged[0].exc_info is not None


def test_health_answers_while_a_solve_runs_and_the_folder_goes_at_shutdown(fast, base_url):
    """One server's life: its folder holds only plotly.js (request copies are removed),
    health answers in well under a second while a plan runs in the worker, and the folder
    is gone after shutdown."""
    import httpx

    from intentguide.serve import ServeSettings, create_app

    app = create_app(ServeSettings(workers=1, preload=False))
    console = app.state.console

    async def session() -> tuple[float, dict, dict]:
        transport = httpx.ASGITransport(app=app)
        async with httpx.AsyncClient(transport=transport, base_url=base_url) as c:
            plan = asyncio.create_task(c.post("/api/plan", timeout=120, json={
                "scenario": "default", **fast, "verify": False}))
            while console.in_flight == 0:
                await asyncio.sleep(0.01)
            t0 = time.perf_counter()
            health = (await c.get("/api/health")).json()
            dt = time.perf_counter() - t0
            assert not plan.done()
            result = (await plan).json()
            for path in ("/api/verify", "/api/safety", "/api/export"):
                r = await c.post(path, json={"trajectory": result["trajectory"]}, timeout=120)
                assert r.status_code == 200, r.text
            return dt, health, result

    console.start()
    folder = console.work_dir
    try:
        assert [p.name for p in folder.iterdir()] == ["plotly.min.js"]
        dt, health, result = asyncio.run(session())
        assert {p.name for p in folder.iterdir()} <= {"plotly.min.js", "cache"}  # no copies
    finally:
        console.stop()
    assert not folder.exists()
    assert health["in_flight"] == 1 and result["trajectory"]["status"] == "converged"
    assert dt < 0.5  # the plan (seconds, in a worker process) does not block health
