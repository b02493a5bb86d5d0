"""Many runs: the same result for any worker count and backend, seeds that reproduce a run
on its own (the summary recomputed from the per-run table: tests/sim/test_sim_cli.py)."""

from __future__ import annotations

import numpy as np
import pytest

from intentguide.sim import SimSettings, simulate

TIMING_COLUMNS = ("wall_s", "resolve_s")


def _rows(sim) -> list[dict]:
    out = []
    for r in sim.records:
        d = {k: v for k, v in vars(r).items() if k not in TIMING_COLUMNS}
        d["resolve_s"] = len(r.resolve_s)
        d["range_m"] = r.range_m.tobytes()
        d["waypoint_roe_m"] = np.asarray(r.waypoint_roe_m).tobytes()
        out.append(d)
    return out


@pytest.mark.slow
def test_a_run_is_reproduced_from_its_seed_alone(flown):
    sim = simulate(flown, SimSettings(replan="none", thrust_scale_sigma=0.05), 3, seed=9)
    one = simulate(flown, SimSettings(replan="none", thrust_scale_sigma=0.05), 1, seed=0,
                   seeds=[sim.records[2].seed])
    a, b = _rows(sim)[2], _rows(one)[0]
    a.pop("index"), b.pop("index")
    assert a == b


@pytest.mark.slow
def test_any_worker_count_and_backend_give_the_same_runs(flown):
    """Re-planning included (the solver cache of a batch must not leak between runs)."""
    cfg = SimSettings(missed_burn="random", thrust_scale_sigma=0.02)
    one = simulate(flown, cfg, 6, seed=3, workers=1)
    two = simulate(flown, cfg, 6, seed=3, workers=2)
    dask = simulate(flown, cfg, 6, seed=3, workers=2, backend="dask")
    assert _rows(one) == _rows(two) == _rows(dask)
    assert sum(r.resolves for r in one.records) > 0


def test_the_envelope_draws_an_ellipsoids_two_range_bounds(flown):
    """A range below an ellipsoid's smallest semi-axis is inside the zone, one above its
    largest outside: the figure draws both lines (a sphere, one)."""
    from dataclasses import replace

    from intentguide.safety.koz import KeepOutZone
    from intentguide.sim.figure import simulation_figure
    from intentguide.sim.summary import describe, runs_table, summary

    sim = simulate(flown, SimSettings(replan="none"), 2, 5)
    doc = summary(runs_table(sim), describe(sim))

    def red_lines(s):
        ax = simulation_figure(s, doc).axes[0]
        return sorted(ln.get_ydata()[0] for ln in ax.get_lines() if ln.get_color() == "tab:red")

    assert red_lines(sim) == [flown.koz.scale_m]
    ell = replace(sim, flown=replace(sim.flown, koz=KeepOutZone((25.0, 45.0, 25.0))))
    assert red_lines(ell) == [25.0, 45.0]
