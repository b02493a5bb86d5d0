"""The truth's fixed-step integrator against the adaptive one it replaced, on the validation
cases of docs/VALIDATION.md.

Every truth run of the product integrates with the fixed-step DOP853 tableau
(`truth.propagate_states` for the mean -> osculating averages, `truth.propagate_pairs` for
chief/deputy pairs and `truth.propagate_relative`); the reference is scipy's adaptive
DOP853 at rtol 1e-12, atol 1e-7 m (`truth.propagate_eci`), put in their place here. The
whole chain is compared: mean -> osculating start, free drift or open loop with impulses,
RTN relative position over 10 chief orbits. Stated tolerance (docs/VALIDATION.md): 0.1 mm
in RTN position over 10 orbits, 1e-6 m between the osculating starts; measured on 39
cases (chief anomalies 0, 7 and 13 of the 20, every free drift, two starts x the three
plans) at most 4.0e-6 m and 9e-8 m. The default suite runs two cases over 3 orbits; the
slow test every case at four anomalies over 10.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from intentguide.astro import truth
from intentguide.astro.elements import KeplerElements
from intentguide.astro.roe import eci_to_rtn_relative

CHIEF = dict(a_m=6738140.0, e=5.581e-4, i_rad=math.radians(51.64),
             raan_rad=math.radians(301.04), argp_rad=math.radians(26.18))
ANOMALIES = np.linspace(0.0, 2.0 * np.pi, 20)  # paper Table 4, docs/VALIDATION.md
FREE = {  # docs/VALIDATION.md, free drift
    "parallel": [0.0, 150.0, 0.0, 50.0, 0.0, 50.0],
    "parallel_centred_70": [0.0, 0.0, 0.0, 70.0, 0.0, 70.0],
    "parallel_minus_vbar_200": [0.0, -200.0, 0.0, 50.0, 0.0, 50.0],
    "anti_parallel": [0.0, 100.0, 0.0, 50.0, 0.0, -50.0],
    "vbar_plus": [0.0, 250.0, 0.0, 0.0, 0.0, 0.0],
    "vbar_minus": [0.0, -250.0, 0.0, 0.0, 0.0, 0.0],
    "general": [5.0, 100.0, 30.0, 20.0, 25.0, 40.0],
}
PLANS = {  # docs/VALIDATION.md, with impulses (node of 900 s -> RTN dv [m/s])
    "radial_normal": {0: [0.02, 0.0, 0.0], 3: [0.0, 0.0, 0.02]},
    "drift_pair": {0: [0.0, 0.01, 0.0], 6: [0.0, -0.01, 0.0]},
    "mixed": {0: [0.01, 0.01, -0.01], 2: [-0.02, -0.01, 0.015], 5: [0.0, 0.0, -0.02]},
}
DT_S = 900.0
TOL_RTN_M = 1e-4      # the stated tolerance (measured <= 4.0e-6 m)
TOL_START_M = 1e-6    # osculating starts: RTN relative position (measured <= 9e-8 m)


def _reference(monkeypatch: pytest.MonkeyPatch) -> None:
    """The adaptive DOP853 (rtol 1e-12) in place of both fixed-step entry points."""
    def states(s: np.ndarray, t_eval: np.ndarray, steps_per_orbit: int = 0) -> np.ndarray:
        t = np.asarray(t_eval, float)
        return truth.propagate_eci(s, (0.0, float(t[-1])), t_eval=t)

    def pairs(c: np.ndarray, d: np.ndarray, owner: np.ndarray, t_eval: np.ndarray,
              *args: object, **kw: object) -> tuple[np.ndarray, np.ndarray]:
        t = np.asarray(t_eval, float)
        m = c.shape[0]
        out = truth.propagate_eci(np.concatenate([c, d]), (0.0, float(t[-1])), t_eval=t)
        return out[:, :m], out[:, m:]

    monkeypatch.setattr(truth, "propagate_states", states)
    monkeypatch.setattr(truth, "propagate_pairs", pairs)


def _run(chief: KeplerElements, x0: list[float], plan: dict[int, list[float]] | None,
         orbits: int = 10) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    if plan is None:
        t = np.linspace(0.0, orbits * chief.period_s, 60 * orbits + 1)
        imp = None
    else:
        n = int(np.ceil(orbits * chief.period_s / DT_S))
        nodes = np.arange(n + 1) * DT_S
        t = np.unique(np.concatenate([nodes, np.linspace(0.0, nodes[-1], 10 * n + 1)]))
        imp = [(nodes[j], np.asarray(dv, float)) for j, dv in plan.items()]
    c0, d0 = truth.initial_eci(chief, np.asarray(x0, float))
    res = truth.propagate_relative(chief, np.asarray(x0, float), t, impulses=imp)
    return np.stack([c0, d0]), res.rtn_m, res.chief_eci


def _compare(monkeypatch: pytest.MonkeyPatch, chief: KeplerElements, x0: list[float],
             plan: dict[int, list[float]] | None, orbits: int = 10) -> tuple[float, float]:
    start, rtn, _ = _run(chief, x0, plan, orbits)
    with monkeypatch.context() as mp:
        _reference(mp)
        ref_start, ref_rtn, _ = _run(chief, x0, plan, orbits)
    s_new = eci_to_rtn_relative(start[0], start[1])[0]
    s_ref = eci_to_rtn_relative(ref_start[0], ref_start[1])[0]
    return (float(np.linalg.norm(s_new - s_ref)),
            float(np.max(np.linalg.norm(rtn - ref_rtn, axis=1))))


@pytest.mark.parametrize(("x0", "plan"), [("general", None), ("parallel", "mixed")])
def test_fixed_step_truth_matches_adaptive_dop853(monkeypatch, x0, plan):
    """Two of the cases in the default suite (the general drifting state, the 3-burn plan)."""
    d_start, d_rtn = _compare(monkeypatch, KeplerElements(mean_anomaly_rad=1.0, **CHIEF),
                              FREE[x0], PLANS[plan] if plan else None, orbits=3)
    assert d_start <= TOL_START_M and d_rtn <= TOL_RTN_M, (d_start, d_rtn)


@pytest.mark.slow
@pytest.mark.parametrize("k", range(0, 20, 5))
def test_every_validation_case_matches_adaptive_dop853(monkeypatch, k):
    chief = KeplerElements(mean_anomaly_rad=float(ANOMALIES[k]), **CHIEF)
    worst = []
    for x0 in FREE.values():
        worst.append(_compare(monkeypatch, chief, x0, None))
    for start in ("parallel", "anti_parallel", "vbar_plus"):
        for plan in PLANS.values():
            worst.append(_compare(monkeypatch, chief, FREE[start], plan))
    w = np.max(np.array(worst), axis=0)
    assert w[0] <= TOL_START_M and w[1] <= TOL_RTN_M, w
