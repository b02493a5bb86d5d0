"""Lexicographic ranking by intent with tolerances, and the end-to-end win counts."""

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from intentguide.errors import InputError
from intentguide.metrics.ranking import (
    TOLERANCES,
    beats,
    dual_win,
    lexicographic_best,
    single_win,
    win_flags,
    win_summary,
)
from intentguide.vocab import METRICS

INTENT = ["fuel", "time", "observation", "safety_margin"]


def cand(fuel=0.1, time=36000.0, obs=-5.0, safety=20.0, status="converged"):
    return {"status": status, "metrics": {"fuel_mps": fuel, "time_s": time,
                                          "observation": obs, "safety_margin_m": safety}}


def test_tolerances_and_beats():
    assert TOLERANCES == {"fuel": 0.01, "time": 900.0, "observation": 1.0,
                          "safety_margin": 5.0}
    assert beats(cand(time=9000.0), cand(time=9900.5), "time")
    assert not beats(cand(time=9000.0), cand(time=9900.0), "time")  # exactly the tolerance
    assert not beats(cand(time=9900.5), cand(time=9000.0), "time")
    assert beats(cand(safety=15.5), cand(safety=10.0), "safety_margin")
    assert not beats(cand(safety=15.0), cand(safety=10.0), "safety_margin")
    assert beats(cand(obs=-2.0), cand(obs=-3.5), "observation")
    assert beats(cand(fuel=0.1), cand(fuel=0.125), "fuel")
    assert not beats(cand(fuel=0.1), cand(fuel=0.105), "fuel")
    assert beats(cand()["metrics"], cand(fuel=1.0)["metrics"], "fuel")  # bare metric dicts
    with pytest.raises(InputError):
        beats(cand(), cand(), "comfort")


def test_ties_within_tolerance_go_to_next_metric():
    cs = [cand(fuel=0.100, time=45000.0), cand(fuel=0.105, time=36000.0),
          cand(fuel=0.2, time=9000.0)]
    assert lexicographic_best(cs, INTENT) == 1
    assert lexicographic_best(cs, ["time", "fuel", "observation", "safety_margin"]) == 2
    # full tie within tolerance on every metric -> lowest index
    cs = [cand(fuel=0.105, time=36500.0, obs=-5.5, safety=22.0), cand()]
    assert lexicographic_best(cs, INTENT) == 0
    # tolerance is measured from the best remaining, not chained
    cs = [cand(fuel=0.100, obs=-9.5), cand(fuel=0.108, obs=-8.0), cand(fuel=0.116, obs=0.0)]
    assert lexicographic_best(cs, INTENT) == 1
    # exactly the tolerance apart is still a tie (-9.0 vs -8.0): lowest index
    cs[0] = cand(fuel=0.100, obs=-9.0)
    assert lexicographic_best(cs, INTENT) == 0


def test_failed_candidates_never_chosen():
    cs = [None, cand(fuel=0.0, status="infeasible"), cand(fuel=0.5),
          {"status": "converged", "metrics": None}]
    assert lexicographic_best(cs, INTENT) == 2
    assert lexicographic_best([None, cand(status="max_iterations")], INTENT) is None
    assert lexicographic_best([], INTENT) is None


def test_win_flags():
    chosen = cand(fuel=0.05, time=36000.0)
    alts = [cand(fuel=0.2, time=36000.0), cand(fuel=0.1, time=45000.0), None,
            cand(fuel=0.0, status="solver_error")]
    assert win_flags(chosen, alts, INTENT) == (True, False)
    s = win_summary(chosen, alts, INTENT)
    assert s == {"top1_win": True, "top2_win": False, "dual_win": False, "single_win": True}
    assert win_flags(chosen, alts, ["time", "fuel", "observation", "safety_margin"]) \
        == (False, True)
    assert win_flags(cand(fuel=0.01, time=9000.0), alts, INTENT) == (True, True)
    assert win_flags(cand(status="infeasible"), alts, INTENT) == (False, False)
    assert win_flags(cand(), [None, cand(status="infeasible")], INTENT) == (True, True)
    assert dual_win(True, True) and not single_win(True, True)
    assert single_win(False, True) and not dual_win(False, True)
    assert not single_win(False, False) and not dual_win(False, False)


finite = st.floats(-100.0, 100.0, allow_nan=False)
cands = st.lists(st.one_of(st.none(), st.builds(
    cand, fuel=st.floats(0.0, 1.0), time=st.sampled_from([9000.0, 9900.0, 27000.0]),
    obs=finite, safety=finite,
    status=st.sampled_from(["converged", "converged", "infeasible"]))), max_size=6)


@settings(max_examples=200, deadline=None, database=None)
@given(cands, st.permutations(list(METRICS)))
def test_lexicographic_best_properties(cs, intent):
    best = lexicographic_best(cs, intent)
    ok = [c for c in cs if c is not None and c["status"] == "converged"]
    if not ok:
        assert best is None
        return
    chosen = cs[best]
    assert chosen["status"] == "converged"
    assert not any(beats(c, chosen, intent[0]) for c in ok)  # nobody beats it on the top metric
    assert win_flags(chosen, [c for c in cs if c is not chosen], intent)[0] in (True, False)


# --- strict selection: ties at float noise ------------------------------------------------
def _obs_cand(fuel: float, safety: float) -> dict:
    c = cand(fuel=fuel, safety=safety)
    c["metrics"]["observation_steps"] = 12
    return c


NOISE_MARGINS = (20.551065901942636, 20.55106590194263)
"""The same start-state margin computed along two plans: 6e-15 m apart."""


@pytest.mark.parametrize("flip", [False, True])
def test_margins_equal_at_float_noise_are_a_tie_decided_by_fuel(flip):
    """The hold-out case: safety margin first, fuel second. The margins differ in their
    last bits only, so fuel decides: 0.1007 m/s, not 0.1016 m/s (strict `==` took the
    first margin as larger and chose 0.1016)."""
    from intentguide.decision.select import TIE_REL, scored, strict_best, strict_order, tied

    assert NOISE_MARGINS[0] > NOISE_MARGINS[1] and tied(*NOISE_MARGINS)
    cands = [_obs_cand(0.1016, NOISE_MARGINS[0]), _obs_cand(0.1007, NOISE_MARGINS[1])]
    if flip:
        cands.reverse()
    intent = ["safety_margin", "fuel", "time", "observation"]
    best = strict_best(scored(cands), intent)
    assert cands[best]["metrics"]["fuel_mps"] == 0.1007
    assert [cands[i]["metrics"]["fuel_mps"] for i in strict_order(scored(cands), intent)] == [
        0.1007, 0.1016]
    # beyond the relative tolerance the margin still decides
    wider = NOISE_MARGINS[1] * (1 + 10 * TIE_REL)
    cands = [_obs_cand(0.1016, wider), _obs_cand(0.1007, NOISE_MARGINS[1])]
    assert not tied(wider, NOISE_MARGINS[1])
    assert strict_best(scored(cands), intent) == 0


def test_tie_rule():
    import math

    from intentguide.decision.select import TIE_REL, tied

    assert TIE_REL == 1e-9
    assert tied(1.0, 1.0 + 0.5e-9) and not tied(1.0, 1.0 + 2e-9)
    assert tied(-math.inf, -math.inf) and not tied(-math.inf, -1e300)
    assert not tied(0.0, 1e-300)  # relative: zero ties only with zero
