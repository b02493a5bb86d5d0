"""The closed loop against independent references: without errors or faults it flies the
nominal plan (its delta-v, its terminal state, and in open loop the range of an independent
truth propagation, scipy's DOP853 with the same burns); a missed burn is recovered by
re-planning and not in open loop; the estimate's mean -> osculating offset is accurate."""

from __future__ import annotations

import numpy as np
import pytest

from intentguide.astro.roe import eci_to_oe, oe_to_roe
from intentguide.astro.truth import osculating_pairs, propagate_relative
from intentguide.scenario.domains import distance_to_domain
from intentguide.sim import SimSettings, fly_batch
from intentguide.sim.settings import BURN_MIN_MPS, SAMPLES_PER_STEP, TERMINAL_TOL_M

NO_ERRORS = {"error_scale": 0.0}


def _burns(flown, skip=()):
    return [(float(flown.t_s[j]), flown.u_mps[j]) for j in range(flown.N)
            if np.linalg.norm(flown.u_mps[j]) >= BURN_MIN_MPS and j not in skip]


def test_open_loop_without_errors_is_the_independent_truth_of_the_plan(flown):
    """Range at every sample against astro.truth.propagate_relative (solve_ivp DOP853,
    rtol 1e-12, from the same mean -> osculating start, the same burns): the batched
    fixed-step truth of the loop agrees to 1 mm; delta-v is the plan's."""
    rec = fly_batch(flown, SimSettings(replan="none", **NO_ERRORS), [0], [1])[0]
    t = np.arange(rec.range_m.size) * flown.dt_s / SAMPLES_PER_STEP
    ref = propagate_relative(flown.chief, flown.x_m[0], t, impulses=_burns(flown))
    # a sample at a burn epoch is pre-impulse in both
    assert np.max(np.abs(rec.range_m - np.linalg.norm(ref.rtn_m, axis=1))) < 1e-3
    assert rec.dv_mps == pytest.approx(flown.fuel_mps, rel=1e-6)
    assert rec.koz_entries == 0 and rec.resolves == 0


def test_closed_loop_without_errors_flies_the_nominal_plan(flown):
    """Re-planning from exact estimates changes nothing of substance: the same delta-v to
    0.5 %, the final waypoint within 0.1 m, no failure, no entry."""
    rec = fly_batch(flown, SimSettings(**NO_ERRORS), [0], [1])[0]
    assert rec.resolves >= 3 and rec.resolve_failures == 0
    assert rec.dv_mps == pytest.approx(flown.fuel_mps, rel=5e-3)
    assert rec.terminal_error_m < 0.1 and rec.terminal_in_domain
    assert rec.koz_entries == 0 and rec.min_range_m > flown.scenario.r_koz_m
    np.testing.assert_allclose(rec.waypoint_roe_m, flown.wp_states_m, atol=0.2)


@pytest.mark.slow
def test_a_missed_burn_is_recovered_by_replanning_not_in_open_loop(flown):
    """Missing the second large burn: open loop drifts out of the target domain (as the
    independent truth without that burn does), re-planning reaches it."""
    big = [k for k, j in enumerate(flown.burn_nodes)
           if np.linalg.norm(flown.u_mps[j]) > 2e-3]
    k = big[1]
    j = flown.burn_nodes[k]
    open_ = fly_batch(flown, SimSettings(replan="none", missed_burn=k, **NO_ERRORS),
                      [0], [1])[0]
    t = flown.t_s
    ref = propagate_relative(flown.chief, flown.x_m[0], t,
                             impulses=_burns(flown, skip=(j,)))
    osc_end = oe_to_roe(eci_to_oe(ref.chief_eci[-1]), eci_to_oe(ref.deputy_eci[-1]))
    ref_end = flown.mean_roe(osc_end[None], flown.N)[0]
    np.testing.assert_allclose(open_.terminal_roe_m, ref_end, atol=2e-3)
    assert distance_to_domain(ref_end, flown.domains[-1], flown.scale) > TERMINAL_TOL_M
    assert not open_.terminal_in_domain and any("missed" in e for e in open_.events)
    closed = fly_batch(flown, SimSettings(missed_burn=k, **NO_ERRORS), [0], [1])[0]
    assert closed.terminal_in_domain and closed.koz_entries == 0
    assert closed.missed_burn_node == j and closed.resolve_failures == 0


def test_the_true_mean_state_is_exact_away_from_the_planned_state(flown):
    """The mean qnsROE the loop reads from the truth (`FlownPlan.mean_roe`, the offset
    linearised about the planned state) for a state 20 m away from the plan in every
    component: within 1 cm of that state (its osculating qnsROE from an independent
    mean -> osculating map at the state itself); the navigation error is 0.2-0.7 m."""
    j = np.array([5, 12])
    x = flown.x_m[j] + 20.0
    c, d = osculating_pairs(flown.chief, flown.t_s[j], x)
    osc = oe_to_roe(eci_to_oe(c), eci_to_oe(d))
    got = np.array([flown.mean_roe(osc[i:i + 1], int(n))[0] for i, n in enumerate(j)])
    assert np.max(np.abs(got - x)) < 0.01
    assert np.max(np.abs(osc - x)) > 0.05   # the offset itself is not negligible


@pytest.mark.slow
def test_safe_mode_drifts_then_resumes_or_stops(flown):
    cfg = SimSettings(replan="every-burn", safe_mode="resume", **NO_ERRORS)
    rec = fly_batch(flown, cfg, [0], [5])[0]
    s, D = rec.safe_mode_node, flown.drift_steps
    assert 0 <= s < flown.N and any("safe mode" in e for e in rec.events)
    assert rec.end_s >= (flown.N + D) * flown.dt_s and rec.koz_entries == 0
    assert rec.terminal_in_domain
    stop = fly_batch(flown, SimSettings(safe_mode="stop", **NO_ERRORS), [0], [5])[0]
    assert stop.end_s == (stop.safe_mode_node + D) * flown.dt_s
