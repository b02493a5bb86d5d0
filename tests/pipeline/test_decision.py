"""The decision stage on real evaluations (waypointer + SCP): over many scenarios x all 24
intents each choice is the strict lexicographic best of its evaluated candidates and its
reason is true; K = 1 is the paper's pipeline; heuristic proposals are seeded and
distinct; none converged is a status with the best attempt; workers give the same
decision as one process."""

from __future__ import annotations

import itertools
import pickle
from dataclasses import replace

import numpy as np
import pytest

from intentguide.decision.evaluate import DecisionEngine, candidates
from intentguide.decision.explain import check
from intentguide.decision.select import oriented
from intentguide.decision.stage import decide, decision_of
from intentguide.errors import InputError
from intentguide.metrics.compute import compute_metrics
from intentguide.metrics.trajectory import MeasuredSolution, solution_trajectory
from intentguide.pipeline import (
    SCPStageSolver,
    StageEvaluator,
    make_reasoner,
    make_waypointer,
    prepare,
)
from intentguide.pipeline.run import run_pipeline
from intentguide.scenario.sampling import sample_scenario
from intentguide.schemas import Candidates, default_scenario
from intentguide.vocab import METRICS

INTENTS = [list(p) for p in itertools.permutations(METRICS)]


@pytest.fixture(scope="module")
def engine():
    ev = StageEvaluator(make_waypointer("neural"), SCPStageSolver())
    with DecisionEngine(ev, 1) as eng:
        yield eng


def _assert_strict_best(trajs, chosen, intent):
    conv = [i for i, t in enumerate(trajs) if t.status == "converged"]
    if not conv:
        assert chosen is None
        return
    key = {i: tuple(oriented(trajs[i].metrics, m) for m in intent) for i in conv}
    assert chosen in conv
    assert all(key[chosen] >= key[i] for i in conv)
    assert all(key[chosen] > key[i] for i in conv if i < chosen)


@pytest.mark.parametrize("n_scenarios, min_plans", [
    (4, 60), pytest.param(12, 200, marks=pytest.mark.slow)])
def test_choices_are_strict_best_and_reasons_true_over_scenarios_and_intents(
        engine, n_scenarios, min_plans):
    """n scenarios x 8 heuristic proposals, evaluated once, chosen for all 24 intents (4 in
    the default suite, 12 in the slow one)."""
    plans = 0
    for i in range(n_scenarios):
        sc = sample_scenario(21, i)
        props = make_reasoner("heuristic", i).propose(sc, list(METRICS), 8).proposals
        trajs = engine.evaluate(sc, [p.plan for p in props])
        cands = candidates(props, trajs)
        for intent in INTENTS:
            d = decision_of(cands, intent)
            _assert_strict_best(trajs, d.chosen, intent)
            if d.chosen is not None:
                assert check(d.explanation, cands, d.chosen, intent) == [], d.reason
                plans += 1
    assert plans >= min_plans


@pytest.mark.parametrize("i", range(3))
def test_neural_decision(engine, i):
    sc = sample_scenario(4, i)
    intent = INTENTS[7 * i]
    dec = decide(sc, intent, make_reasoner("neural"), engine, 5)
    assert len(dec.candidates) == 5 and dec.answers >= 5
    _assert_strict_best([c.outcome for c in dec.candidates], dec.chosen, intent)
    doc = Candidates.model_validate(dec.candidates_json().model_dump(by_alias=True))
    assert doc.chosen == dec.chosen and [c.rank for c in doc.candidates] == list(range(5))
    if dec.chosen is not None:
        assert check(dec.explanation, dec.candidates, dec.chosen, intent) == []
        assert dec.plan.reasoning == dec.reason == dec.explanation.text()
        assert dec.rationale == dec.candidates[dec.chosen].plan.reasoning
    for k in ("propose_s", "evaluate_s", "select_s", "total_s"):
        assert dec.timings_s[k] >= 0


@pytest.mark.parametrize("reasoning", ["neural", "heuristic"])
def test_search_1_is_the_paper_pipeline(reasoning):
    sc, intent = default_scenario(), list(METRICS)
    reasoner, wpt, solver = make_reasoner(reasoning, 5), make_waypointer("neural"), \
        SCPStageSolver()
    res = run_pipeline(sc, intent, reasoner, wpt, solver, verify=False, search=1)
    sc2, plan, wps = prepare(sc, intent, reasoner, wpt)
    traj = solver.solve(sc2, wps, plan)
    assert (res.plan.b_seq, res.plan.tf_s) == (plan.b_seq, plan.tf_s)
    assert res.waypoints == traj.waypoints      # where the solve put the stage's waypoints
    assert [w.domain for w in traj.waypoints.waypoints] == [w.domain for w in wps.waypoints]
    assert res.trajectory.metrics == traj.metrics
    assert len(res.decision.candidates) == 1


def test_heuristic_proposals_are_seeded_distinct_and_start_with_the_plan():
    sc, intent = default_scenario(), list(METRICS)
    a = make_reasoner("heuristic", 3).propose(sc, intent, 6).proposals
    b = make_reasoner("heuristic", 3).propose(sc, intent, 6).proposals
    assert [p.plan for p in a] == [p.plan for p in b]
    assert a[0].plan == make_reasoner("heuristic", 3).plan(sc, intent)
    assert len({(tuple(p.plan.b_seq), p.plan.tf_s) for p in a}) == 6
    assert make_reasoner("heuristic", 4).propose(sc, intent, 6).proposals != a


def test_every_reasoner_proposes_through_the_protocol():
    """The heuristic and neural reasoners and the operator's plan are Proposers: rank 0
    is the plan each answers alone; the operator's plan is K = 1 without an answer
    filter; the neural scorer asks its decoder whether the model has tree attention."""
    from intentguide.decision.propose import OperatorPlan

    sc, intent = default_scenario(), list(METRICS)
    plan = make_reasoner("heuristic", 1).plan(sc, intent)
    got = OperatorPlan(plan).propose(sc, intent, 1)
    assert [(p.plan, p.rank, p.score) for p in got.proposals] == [(plan, 0, None)]
    assert got.answers is None
    with pytest.raises(InputError, match="^search: reasoner 'operator' proposes one plan"):
        OperatorPlan(plan).propose(sc, intent, 2)
    with pytest.raises(InputError, match="^intent"):
        OperatorPlan(plan).propose(sc, intent, 1, admit=lambda spec, n: True)
    neural = make_reasoner("neural")
    assert neural.decoder.tree_attention and neural.decoder.numpy
    first = neural.propose(sc, intent, 2).proposals[0].plan
    alone = neural.plan(sc, intent)
    assert (first.b_seq, first.tf_s, first.reasoning) == (alone.b_seq, alone.tf_s,
                                                          alone.reasoning)


def test_bad_search_and_workers(engine):
    for k in (0, True, 2.0):
        with pytest.raises(InputError, match="^search"):
            make_reasoner("heuristic").propose(default_scenario(), list(METRICS), k)
        with pytest.raises(InputError, match="^search"):
            decide(default_scenario(), list(METRICS), make_reasoner("heuristic"), engine, k)
    with pytest.raises(InputError, match="^workers"):
        DecisionEngine(StageEvaluator(None, None), 0)
    for t in (0, True, 1.5):
        with pytest.raises(InputError, match="^threads"):
            DecisionEngine(StageEvaluator(None, None), 1, t)


def test_two_threads_decide_as_one(engine):
    """The one-process decision on two threads (`decision.evaluate`, the pipeline's
    default on two cores): the same candidates, bit for bit, in proposal order, with
    proposal 0 started while the rest are ranked."""
    sc = sample_scenario(3, 1)
    intent = ["safety_margin", "fuel", "time", "observation"]
    reasoner = make_reasoner("neural")
    with DecisionEngine(engine.evaluator, 1, 2) as two:
        assert two.parallel
        b = decide(sc, intent, reasoner, two, 5)
    a = decide(sc, intent, reasoner, engine, 5)
    assert a.chosen == b.chosen and a.reason == b.reason
    assert [c.plan for c in a.candidates] == [c.plan for c in b.candidates]
    assert [c.metrics for c in a.candidates] == [c.metrics for c in b.candidates]
    assert all(np.array_equal(x.outcome.roe_m, y.outcome.roe_m)
               and np.array_equal(x.outcome.dv_rtn_mps, y.outcome.dv_rtn_mps)
               for x, y in zip(a.candidates, b.candidates, strict=True))


def test_solve_threads_follow_the_environment(monkeypatch):
    from intentguide.decision.evaluate import (
        MAX_SOLVE_THREADS,
        THREADS_ENV,
        solve_threads,
        trim_heap,
    )

    assert isinstance(trim_heap(), bool)  # glibc's malloc_trim where there is one

    monkeypatch.setenv(THREADS_ENV, "3")
    assert solve_threads() == 3 and solve_threads(processes=8) == 3  # the setting wins
    monkeypatch.delenv(THREADS_ENV)
    assert solve_threads(processes=64) == 1  # the cores shared by that many processes
    for bad in ("0", "x", ""):
        monkeypatch.setenv(THREADS_ENV, bad)
        assert 1 <= solve_threads() <= MAX_SOLVE_THREADS


class _NeverConverges:
    """The real evaluator with the solver's verdict replaced: exercises the branch."""

    def __init__(self, inner):
        self.inner = inner

    def __call__(self, scenario, plan):
        t = self.inner(scenario, plan)
        v = 0.001 * plan.tf_s / scenario.dt_s
        res = replace(t.solution.result, status="max_iterations", max_violation=v,
                      diagnosis=f"violation {v:g}")
        return MeasuredSolution.of(replace(t.solution, result=res), None)


def test_none_converged_is_a_status_with_the_best_attempt(engine):
    sc = default_scenario()
    with DecisionEngine(_NeverConverges(engine.evaluator), 1) as eng:
        dec = decide(sc, list(METRICS), make_reasoner("heuristic", 2), eng, 4)
    assert dec.chosen is None and dec.status == "max_iterations"
    tfs = [c.plan.tf_s for c in dec.candidates]
    assert dec.attempt == tfs.index(min(tfs))
    assert "None of the 4 evaluated plans converged" in dec.reason
    assert dec.diagnosis in dec.reason
    assert dec.candidates_json().chosen is None


@pytest.mark.slow
def test_two_workers_decide_as_one():
    sc, intent = sample_scenario(6, 1), ["time", "safety_margin", "fuel", "observation"]
    reasoner = make_reasoner("neural")
    ev = StageEvaluator(make_waypointer("neural"), SCPStageSolver())
    with DecisionEngine(ev, 1) as one, DecisionEngine(ev, 2) as two:
        a, b = decide(sc, intent, reasoner, one, 6), decide(sc, intent, reasoner, two, 6)
    assert a.chosen == b.chosen and a.reason == b.reason
    assert [c.metrics for c in a.candidates] == [c.metrics for c in b.candidates]
    assert [c.outcome.trajectory().to_json()["roe_m"] for c in a.candidates] == \
        [c.outcome.trajectory().to_json()["roe_m"] for c in b.candidates]


def test_the_scp_stage_returns_the_typed_solution_with_its_metrics_recomputed(engine):
    """The SCP stage's MeasuredSolution: its metrics are the trajectory's, recomputed from
    its arrays (`compute_metrics`); its JSON is the file's (`solution_trajectory` with the
    strict-JSON solver info); it survives the pool's pickling unchanged."""
    sc = default_scenario()
    plan = make_reasoner("heuristic", 1).plan(sc, list(METRICS))
    ms = engine.evaluator(sc, plan)
    assert isinstance(ms, MeasuredSolution) and ms.status == "converged"
    from intentguide.scenario.context import chief_elements

    again = compute_metrics(chief_elements(sc.chief), ms.t_s, ms.roe_m, ms.dv_rtn_mps,
                            sc.r_koz_m)
    assert ms.metrics == again
    assert np.array_equal(ms.roe_m, ms.solution.result.x) and ms.waypoints.waypoints
    doc = ms.trajectory().to_json()
    ref = solution_trajectory(ms.solution).to_json()
    assert {k: v for k, v in doc.items() if k != "solver"} == \
        {k: v for k, v in ref.items() if k != "solver"}
    assert doc["metrics"]["fuel_mps"] == float(np.linalg.norm(ms.dv_rtn_mps, axis=1).sum())
    back = pickle.loads(pickle.dumps(ms))
    assert back.metrics == ms.metrics and np.array_equal(back.roe_m, ms.roe_m)
    assert back.trajectory().to_json()["roe_m"] == doc["roe_m"]


class _EarlyEngine(DecisionEngine):
    """A serial engine that says it is parallel: `submit` runs the case at once and logs
    it, so the test sees when proposal 0 starts relative to the ranking of the rest."""

    def __init__(self, evaluator, log):
        super().__init__(evaluator, 1)
        self.log = log

    @property
    def parallel(self):
        return True

    def submit(self, scenario, plan):
        from concurrent.futures import Future

        self.log.append(("submit", plan.b_seq, plan.tf_s))
        f = Future()
        f.set_result(self.evaluator(scenario, plan))
        return f

    def evaluate(self, scenario, plans, started=None):
        self.log.append(("evaluate", sorted(started or {})))
        out = [started[i].result() if i in (started or {}) else self.evaluator(scenario, p)
               for i, p in enumerate(plans)]
        return out


def test_proposal_0_starts_before_the_others_are_ranked(engine):
    from intentguide.learning.reasoning import propose as prop

    sc, intent = sample_scenario(6, 1), ["time", "safety_margin", "fuel", "observation"]
    reasoner = make_reasoner("neural")
    log = []
    real = prop.score_tails_tree

    def scoring(*a, **kw):
        log.append(("score",))
        return real(*a, **kw)

    prop.score_tails_tree = scoring
    try:
        early = decide(sc, intent, reasoner, _EarlyEngine(engine.evaluator, log), 4)
    finally:
        prop.score_tails_tree = real
    p0 = early.candidates[0].plan
    assert log[0] == ("submit", p0.b_seq, p0.tf_s) and log[1] == ("score",)
    assert log[2] == ("evaluate", [0])
    plain = decide(sc, intent, reasoner, engine, 4)
    assert (early.chosen, early.reason) == (plain.chosen, plain.reason)
    assert [c.metrics for c in early.candidates] == [c.metrics for c in plain.candidates]
