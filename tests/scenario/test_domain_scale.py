"""Table 1 scaled with the keep-out radius (`scenario.domains`): the paper's
domains exactly up to 40 m, every range times r_koz / 40 m above it, so a keep-out sphere
of 100 m does not swallow the passively safe domains; consistent at every call site that
checks, samples or parametrises a domain state."""

from __future__ import annotations

import numpy as np
import pytest

from intentguide.errors import InputError
from intentguide.safety.start import check_start_clear
from intentguide.scenario.admissibility import x0_domain
from intentguide.scenario.context import chief_elements
from intentguide.scenario.domains import (
    DOMAIN_BOXES,
    REFERENCE_R_KOZ_M,
    boxes,
    distance_to_domain,
    domain_of,
    domain_param_to_roe,
    domain_scale,
    ei_sign,
    roe_to_domain_param,
    sample_in_domain,
)
from intentguide.scenario.heuristics import heuristic_plan, heuristic_waypoints
from intentguide.scenario.sampling import R_KOZ_CHOICES_M, sample_scenario
from intentguide.schemas import default_scenario
from intentguide.vocab import DOMAINS


def test_scale_is_one_on_the_papers_radii_and_linear_above():
    assert REFERENCE_R_KOZ_M == max(R_KOZ_CHOICES_M)
    for r in (5.0, 10.0, *R_KOZ_CHOICES_M):
        assert domain_scale(r) == 1.0
        assert boxes(domain_scale(r)) == DOMAIN_BOXES
    assert domain_scale(60.0) == 1.5 and domain_scale(100.0) == 2.5
    b = boxes(2.5)
    assert b["b"].dlambda_m == (250.0, 625.0) and b["b"].ei_m == (75.0, 175.0)
    assert b["c"].ei_m == (-12.5, 12.5) and b["a"].dlambda_m == (-12.5, 12.5)
    with pytest.raises(ValueError, match="scale"):
        boxes(0.5)


def test_every_domain_function_is_the_unit_one_scaled():
    rng = np.random.default_rng(3)
    s = 2.5
    x = rng.uniform(-300, 300, size=(200, 6))
    p = rng.uniform(0, 1, size=(200, 2))
    for d in DOMAINS:
        np.testing.assert_allclose(distance_to_domain(s * x, d, s), s * distance_to_domain(x, d),
                                   rtol=1e-12, atol=1e-9)
        for sign in (1, -1):
            w = domain_param_to_roe(d, p, sign, s)
            np.testing.assert_allclose(w, s * domain_param_to_roe(d, p, sign), rtol=1e-12)
            np.testing.assert_allclose(distance_to_domain(w, d, s), 0.0, atol=1e-9)
            q, sg = roe_to_domain_param(d, w, s)
            np.testing.assert_allclose(q, p, atol=1e-12)
        a, b = np.random.default_rng(9), np.random.default_rng(9)
        np.testing.assert_allclose(sample_in_domain(a, d, None, s), s * sample_in_domain(b, d))
    y = np.array([0.0, 0.0, 0.0, 10.0, 0.0, 10.0])  # |v| = 10: safe at scale 1, axis at 2.5
    assert ei_sign(y) == 1 and ei_sign(y, 2.5) == 0


def test_the_scaled_domains_clear_their_keep_out_zone():
    # the nearest corner of the safe domain b (dlambda lo, |v| lo): its one-orbit free
    # drift clears r_koz at every scale, while Table 1's own corner does not clear 100 m
    base = default_scenario()
    for r in (40.0, 60.0, 100.0):
        s = domain_scale(r)
        corner = [0.0, 100.0 * s, 0.0, 30.0 * s, 0.0, 30.0 * s]
        sc = base.model_copy(update={"r_koz_m": r, "x0_roe_m": corner})
        assert x0_domain(sc) == "b"
        check_start_clear(sc, chief_elements(sc.chief))
    sc = base.model_copy(update={"r_koz_m": 100.0,
                                 "x0_roe_m": [0.0, 100.0, 0.0, 30.0, 0.0, 30.0]})
    with pytest.raises(InputError):
        check_start_clear(sc, chief_elements(sc.chief))


def test_a_table_1_start_is_refused_under_a_larger_keep_out_radius():
    sc = default_scenario().model_copy(update={"r_koz_m": 100.0})  # x0 in Table 1's b
    assert domain_of(np.asarray(sc.x0_roe_m))[0] == "b"
    with pytest.raises(InputError) as e:
        x0_domain(sc)
    assert e.value.field == "scenario.x0_roe_m" and "scaled x2.5" in e.value.expected


def test_the_papers_sampler_is_unchanged_and_the_heuristic_stays_in_the_scaled_boxes():
    # every paper draw has r_koz <= 40 m: scale 1, so the pinned datasets keep their hashes
    assert {sample_scenario(4, i).r_koz_m for i in range(50)} <= set(R_KOZ_CHOICES_M)
    base = sample_scenario(4, 0)
    s = 2.5
    sc = base.model_copy(update={"r_koz_m": 100.0,
                                 "x0_roe_m": [s * v for v in base.x0_roe_m]})
    plan = heuristic_plan(sc, np.random.default_rng(0))
    wps = heuristic_waypoints(sc, plan, np.random.default_rng(1))
    for w in wps.waypoints:
        assert distance_to_domain(np.asarray(w.roe_m), w.domain, s) <= 1e-6
        assert distance_to_domain(np.asarray(w.roe_m), w.domain) > 1e-6  # not Table 1


def test_plan_at_a_100_m_keep_out_radius_is_safe_end_to_end():
    from intentguide.pipeline import SCPStageSolver, make_reasoner, make_waypointer
    from intentguide.pipeline.run import run_pipeline
    from intentguide.vocab import METRICS

    base = default_scenario()
    sc = base.model_copy(update={"r_koz_m": 100.0,
                                 "x0_roe_m": [2.5 * v for v in base.x0_roe_m]})
    res = run_pipeline(sc, list(METRICS), make_reasoner("heuristic", 0),
                       make_waypointer("neural"), SCPStageSolver(), verify=True)
    assert res.status == "converged"
    assert res.verification is not None and res.verification.passed
    assert res.trajectory.metrics["safety_margin_m"] >= 0.0
    for w in res.waypoints.waypoints:
        assert distance_to_domain(np.asarray(w.roe_m), w.domain, 2.5) <= 1e-6
    # the truth-vs-plan one-step limit grows with the node ranges (`scp.verify`): 0.75 m up
    # to 400 m; these nodes reach beyond it
    from intentguide.scp.verify import TRUTH_STEP_ERR_M, TRUTH_STEP_REF_RANGE_M

    step = next(c for c in res.verification.checks if c.name.startswith("truth vs plan, one"))
    assert step.limit > TRUTH_STEP_ERR_M and "largest node range" in step.detail
    r_max = float(step.detail.split()[3])
    assert step.limit == pytest.approx(TRUTH_STEP_ERR_M * r_max / TRUTH_STEP_REF_RANGE_M,
                                       rel=1e-2)
    small = run_pipeline(base, list(METRICS), make_reasoner("heuristic", 0),
                         make_waypointer("neural"), SCPStageSolver(), verify=True)
    step = next(c for c in small.verification.checks if c.name.startswith("truth vs plan, one"))
    assert step.limit == TRUTH_STEP_ERR_M and step.detail == ""
