"""Pipeline stages, registries and operator overrides (valid and invalid, with messages)."""

from __future__ import annotations

import pytest

from intentguide.errors import InputError
from intentguide.pipeline import (
    REASONERS,
    HeuristicReasoner,
    HeuristicWaypointer,
    Reasoner,
    SCPStageSolver,
    Solver,
    Waypointer,
    make_reasoner,
    make_waypointer,
    parse_behaviors,
    parse_intent,
    plan_from_behaviors,
    prepare,
    run_pipeline,
)
from intentguide.scenario.admissibility import check_plan, check_waypoints
from intentguide.schemas import Plan, Waypoints, default_scenario, dump

# The default scenario's x0 lies in domain b; circumnavigation from b is
# drift_minus_v (b->a), station_keeping (a->a), then one of four exits (Table 3), with
# windows (13, 30), (19, 30), (13, 30) steps: N in [45, 90], midpoint 67.
SEQ = ["drift_minus_v", "station_keeping", "drift_minus_v"]
INTENT = ["fuel", "time", "observation", "safety_margin"]


@pytest.fixture
def scenario():
    return default_scenario()


def _error(fn, *args):
    with pytest.raises(InputError) as exc:
        fn(*args)
    return str(exc.value)


def test_stages_satisfy_protocols():
    assert isinstance(HeuristicReasoner(0), Reasoner)
    assert isinstance(HeuristicWaypointer(0), Waypointer)
    assert isinstance(SCPStageSolver(), Solver)


def test_unknown_stage_names_list_the_choices():
    msg = _error(make_reasoner, "oracle", 0)
    assert msg == "reasoning: unknown stage 'oracle' (expected one of heuristic, neural)"
    msg = _error(make_waypointer, "magic", 0)
    assert msg == "waypointer: unknown stage 'magic' (expected one of heuristic, neural)"


def test_registering_a_stage_plugs_it_in(scenario, monkeypatch):
    class Fixed:
        name = "fixed"

        def __init__(self, seed: int) -> None:
            self.seed = seed

        def plan(self, scenario, intent):
            return plan_from_behaviors(scenario, SEQ)

    monkeypatch.setitem(REASONERS, "fixed", Fixed)
    sc, plan, wps = prepare(scenario, INTENT, make_reasoner("fixed", 3),
                            make_waypointer("heuristic", 3))
    assert plan.b_seq == SEQ and [w.behavior for w in wps.waypoints] == SEQ


def test_heuristic_stages_are_reproducible_from_the_seed(scenario):
    a = HeuristicReasoner(5).plan(scenario, INTENT)
    b = HeuristicReasoner(5).plan(scenario, INTENT)
    assert dump(a) == dump(b)
    wa = HeuristicWaypointer(5).waypoints(scenario, a)
    wb = HeuristicWaypointer(5).waypoints(scenario, a)
    assert dump(wa) == dump(wb)
    check_waypoints(scenario, a, wa)
    plans = {tuple(HeuristicReasoner(s).plan(scenario, INTENT).b_seq) for s in range(12)}
    assert len(plans) > 1
    assert _error(HeuristicReasoner, -1).startswith("seed: must be a non-negative")


def test_intent_parsing(scenario):
    assert parse_intent(None, scenario) == scenario.intent
    assert parse_intent("fuel, time,observation,safety_margin", scenario) == INTENT
    assert _error(parse_intent, "fuel,time", scenario) == (
        "intent: expected a permutation of fuel,time,observation,safety_margin, "
        "got 'fuel,time'")
    no_intent = scenario.model_copy(update={"intent": None})
    assert _error(parse_intent, None, no_intent).startswith(
        "intent: is required: the scenario has no intent")


def test_behaviors_override_valid(scenario):
    plan = plan_from_behaviors(scenario, parse_behaviors(",".join(SEQ)))
    assert plan.source == "operator" and plan.b_seq == SEQ
    assert plan.tf_s == 67 * 900.0  # midpoint of [45, 90] steps
    assert plan.reasoning.startswith("operator override")
    check_plan(scenario, plan)


@pytest.mark.parametrize(("behaviors", "message"), [
    ("drift_minus_v,warp_drive,drift_minus_v",
     "behaviors[1]: unknown behaviour 'warp_drive' (expected one of station_keeping, "),
    ("station_keeping,station_keeping,drift_minus_v",
     "behaviors[0]: 'station_keeping' is not admissible from domain 'b' for mission "
     "'circumnavigation' (allowed: drift_minus_v)"),
    ("drift_minus_v,drift_minus_v",
     "behaviors[1]: 'drift_minus_v' is not admissible from domain 'a' for mission "
     "'circumnavigation' (allowed: station_keeping)"),
    ("drift_minus_v,station_keeping",
     "behaviors: is incomplete for mission 'circumnavigation': it ends in domain 'a'; "
     "expected next: drift_plus_v, drift_minus_v, retreat_to_plus_vbar, "
     "retreat_to_minus_vbar"),
    ("drift_minus_v,,station_keeping", "behaviors: expected comma-separated behaviour"),
])
def test_behaviors_override_invalid(scenario, behaviors, message):
    def build(text):
        return plan_from_behaviors(scenario, parse_behaviors(text))

    assert _error(build, behaviors).startswith(message)


def _plan(**kw):
    d = {"schema": "intentguide.plan/1", "reasoning": "mine", "tf_s": 60 * 900.0,
         "b_seq": SEQ, "source": "operator"}
    d.update(kw)
    return Plan.model_validate(d)


def test_plan_override_is_checked(scenario):
    r, w = HeuristicReasoner(0), HeuristicWaypointer(0)
    _, plan, wps = prepare(scenario, INTENT, r, w, plan_override=_plan())
    assert plan.reasoning == "mine" and plan.b_seq == SEQ
    assert sum(wp.steps for wp in wps.waypoints) == 60
    bad = _plan(b_seq=["drift_minus_v", "drift_plus_v", "drift_minus_v"])
    assert _error(prepare, scenario, INTENT, r, w, bad).startswith(
        "plan.b_seq[1]: 'drift_plus_v' is not admissible from domain 'a'")
    assert _error(prepare, scenario, INTENT, r, w, _plan(tf_s=200 * 900.0)) == (
        "plan.tf_s: gives N = 200 steps of 900 s, expected 45 to 90 steps (40500 to 81000 s) "
        "for this sequence")


def _waypoints(scenario, plan):
    return HeuristicWaypointer(1).waypoints(scenario, plan)


def test_waypoints_override_is_checked_against_the_plan(scenario):
    r, w = HeuristicReasoner(0), HeuristicWaypointer(0)
    plan = _plan()
    good = _waypoints(scenario, plan)
    _, _, wps = prepare(scenario, INTENT, r, w, plan, good)
    assert dump(wps) == dump(good)

    d = dump(good)
    d["waypoints"] = d["waypoints"][:2]
    few = Waypoints.model_validate(d)
    assert _error(prepare, scenario, INTENT, r, w, plan, few) == (
        "waypoints.waypoints: expected 3 waypoints (one per behaviour of the plan), got 2")

    d = dump(good)
    d["waypoints"][2]["domain"] = "e"
    assert _error(prepare, scenario, INTENT, r, w, plan, Waypoints.model_validate(d)) == (
        "waypoints.waypoints[2].domain: expected 'd', the target domain of 'drift_minus_v' "
        "from 'a', got 'e'")

    d = dump(good)
    d["waypoints"][0]["steps"] = 5
    assert _error(prepare, scenario, INTENT, r, w, plan, Waypoints.model_validate(d)) == (
        "waypoints.waypoints[0].steps: expected 13 to 30 steps for 'drift_minus_v' (phase 1 "
        "of circumnavigation), got 5")

    d = dump(good)
    d["waypoints"][0]["roe_m"][3] = 500.0
    assert _error(prepare, scenario, INTENT, r, w, plan, Waypoints.model_validate(d)
                  ).startswith("waypoints.waypoints[0].roe_m: lies ")


def test_waypoints_override_against_the_reasoners_plan_says_how_to_fix(scenario):
    r, w = HeuristicReasoner(0), HeuristicWaypointer(0)
    reasoned = r.plan(scenario, INTENT)
    exit_ = "retreat_to_plus_vbar" if reasoned.b_seq[2] != "retreat_to_plus_vbar" else SEQ[2]
    other = _plan(b_seq=SEQ[:2] + [exit_])  # differs from the reasoner's plan
    msg = _error(prepare, scenario, INTENT, r, w, None, _waypoints(scenario, other))
    assert msg.startswith("waypoints.waypoints")
    assert msg.endswith("give `behaviors` or `plan` matching the waypoints)")


def test_run_pipeline_with_overrides(scenario):
    plan = plan_from_behaviors(scenario, SEQ)
    wps = _waypoints(scenario, plan)
    res = run_pipeline(scenario, INTENT, HeuristicReasoner(0), HeuristicWaypointer(0),
                       SCPStageSolver(), plan_override=plan, waypoints_override=wps,
                       verify=False)
    assert (res.plan_source, res.waypoints_source) == ("override", "override")
    doc = res.trajectory.trajectory().to_json()
    assert res.trajectory.plan == plan and doc["plan"] == dump(plan)
    assert res.trajectory.waypoints == wps and doc["waypoints"] == dump(wps)
    assert res.trajectory.scenario.intent == INTENT and doc["scenario"]["intent"] == INTENT
    assert res.status in ("converged", "max_iterations", "infeasible", "solver_error")
    assert res.verification is None
