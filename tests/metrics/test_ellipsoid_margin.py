"""The safety-margin metric measures the keep-out zone in force: with an RTN ellipsoid it is
the smallest distance beyond the ellipsoid along the ray from the chief (checked against a
bisection on each ray), with a sphere of the same radius as the ellipsoid it is today's
sphere margin."""

from __future__ import annotations

import numpy as np
import pytest

from intentguide.metrics.compute import compute_metrics, dense_positions, ellipsoid_margins
from intentguide.scenario.context import chief_elements
from intentguide.scenario.heuristics import heuristic_plan, heuristic_waypoints
from intentguide.schemas import default_scenario
from intentguide.scp.api import solve


def _ray_margin(p: np.ndarray, axes: np.ndarray) -> float:
    """|p| minus the radius of the ellipsoid's surface along p's direction, by bisection."""
    d = p / np.linalg.norm(p)
    lo, hi = 0.0, 10.0 * float(axes.max())
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if np.sum((mid * d / axes) ** 2) < 1.0 else (lo, mid)
    return float(np.linalg.norm(p) - 0.5 * (lo + hi))


def test_ellipsoid_margins_against_bisection():
    rng = np.random.default_rng(3)
    axes = np.array([20.0, 45.0, 30.0])
    pts = rng.normal(size=(50, 3)) * 60.0
    got = ellipsoid_margins(pts, axes)
    want = [_ray_margin(p, axes) for p in pts]
    assert np.allclose(got, want, atol=1e-9)
    sphere = ellipsoid_margins(pts, [30.0, 30.0, 30.0])
    assert np.allclose(sphere, np.linalg.norm(pts, axis=1) - 30.0, atol=1e-12)


@pytest.fixture(scope="module")
def solved():
    sc = default_scenario()
    rng = np.random.default_rng(0)
    plan = heuristic_plan(sc, rng)
    return sc, solve(sc, heuristic_waypoints(sc, plan, rng), plan)


def test_metric_uses_the_zone_in_force(solved):
    sc, sol = solved
    chief = chief_elements(sc.chief)
    args = (chief, sol.t_s, sol.roe_m, sol.dv_rtn_mps, sc.r_koz_m)
    sphere = compute_metrics(*args)["safety_margin_m"]
    same = compute_metrics(*args, koz_semi_axes_m=[sc.r_koz_m] * 3)["safety_margin_m"]
    assert same == pytest.approx(sphere, abs=1e-9)
    axes = np.array([15.0, 40.0, 25.0])
    ell = compute_metrics(*args, koz_semi_axes_m=axes)["safety_margin_m"]
    _, pos = dense_positions(chief, sol.t_s, sol.roe_m, sol.dv_rtn_mps)
    assert ell == pytest.approx(min(_ray_margin(p, axes) for p in pos), abs=1e-6)
    assert ell != pytest.approx(sphere, abs=1e-3)  # the ellipsoid is not the sphere here
