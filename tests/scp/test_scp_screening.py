"""Screened trial merits at long horizons (scp/solver.py, module docstring step 3): a
trial is rejected on a lower bound of its merit from the current iterate's largest local
maxima of c, and the full merit is computed only when the bound passes. Both acceptance
tests are monotone in the merit, so the iterates are exactly those of the full merit."""

import numpy as np
import pytest

import intentguide.scp.solver as scp_solver
from intentguide.scenario.heuristics import heuristic_plan, heuristic_waypoints
from intentguide.scenario.sampling import sample_scenario
from intentguide.schemas import Scenario
from intentguide.scp.api import solve
from intentguide.scp.solver import SCPSettings, SCPSolver


def _case(i):
    sc = Scenario.model_validate(sample_scenario(27, i)).model_copy(
        update={"drift_orbits": 5.0})
    pl = heuristic_plan(sc, np.random.default_rng([27, i, 1]))
    return sc, heuristic_waypoints(sc, pl, np.random.default_rng([27, i, 2])), pl


@pytest.mark.parametrize("i", [3, 8])   # converged after 2 rejections; infeasible, 32
def test_screened_merits_give_the_full_merits_iterates(i, monkeypatch):
    sc, wp, pl = _case(i)
    calls = {"full": 0}
    merit = SCPSolver.merit

    def counted(self, *a, **k):
        calls["full"] += 1
        return merit(self, *a, **k)

    monkeypatch.setattr(SCPSolver, "merit", counted)
    runs = []
    for limit in (scp_solver.SCREEN_MIN_SAMPLES, 10**9):   # screened, then never
        monkeypatch.setattr(scp_solver, "SCREEN_MIN_SAMPLES", limit)
        calls["full"] = 0
        sol = solve(sc, wp, pl, SCPSettings(waypoint_regions="none"))
        runs.append((sol, calls["full"]))
    (a, na), (b, nb) = runs
    assert a.result.history[0].trust_radius_m > 0 and len(a.result.history) > 3
    assert a.status == b.status and a.result.iterations == b.result.iterations
    np.testing.assert_array_equal(a.roe_m, b.roe_m)
    np.testing.assert_array_equal(a.dv_rtn_mps, b.dv_rtn_mps)
    assert [h.accepted for h in a.result.history] == [h.accepted for h in b.result.history]
    assert [h.trust_radius_m for h in a.result.history] == [
        h.trust_radius_m for h in b.result.history]
    assert na < nb                     # rejected trials never saw the full grid
    for ha, hb in zip(a.result.history, b.result.history, strict=True):
        if not ha.accepted:            # a screened rejection records an upper bound
            assert ha.actual >= hb.actual - 1e-12
