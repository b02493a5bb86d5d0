"""Out-of-distribution detection: the training ranges are those of the sampler the shipped
models were trained on (the reasoner: the paper's distribution; the waypointer: the
paper's and the broad one, as its model card says), every feature outside is named, and
`plan` warns and records it."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from intentguide.astro.stm import rtn_map
from intentguide.cli import app
from intentguide.learning.distribution import (
    REASONER_ECCENTRICITY_MAX,
    TRAINING_DISTRIBUTIONS,
    TRAINING_RANGES,
    X0_RESOLUTION_M,
    eccentricity_effect_m,
    out_of_distribution,
    scenario_features,
)
from intentguide.learning.waypoints import shipped_model_dir
from intentguide.pipeline.run import learned_out_of_distribution
from intentguide.scenario.context import chief_elements
from intentguide.scenario.domains import distances
from intentguide.scenario.inputs import load_scenario, resolve_scenario
from intentguide.scenario.sampling import sample_scenario
from intentguide.schemas import DEFAULT_CHIEF, default_scenario

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def x0_range_m(sc) -> float:
    return float(np.linalg.norm(rtn_map(chief_elements(sc.chief), np.array([0.0]))[0, :3]
                                @ np.asarray(sc.x0_roe_m)))


def test_training_cases_are_in_distribution():
    # the sampler of both models' training data (model cards: intentguide.dataset/1, seed 1)
    for i in range(40):
        assert out_of_distribution(sample_scenario(1, i)) == []
    assert out_of_distribution(default_scenario()) == []


def test_ranges_are_the_samplers():
    rng = {r.name: (r.lo, r.hi) for r in TRAINING_RANGES["reasoner"]}
    seen = [scenario_features(sample_scenario(3, i)) for i in range(60)]
    assert rng["r_koz"] == (min(f["r_koz"] for f in seen), max(f["r_koz"] for f in seen))
    assert rng["beta"] == (min(f["beta"] for f in seen), max(f["beta"] for f in seen))
    wide = {r.name: (r.lo, r.hi) for r in TRAINING_RANGES["waypointer"]}
    broad = [scenario_features(sample_scenario(3, i, distribution="broad"))
             for i in range(200)]
    for name in ("chief_altitude", "chief_inclination", "chief_eccentricity", "r_koz",
                 "beta", "steps_per_orbit"):
        lo, hi = wide[name]
        assert lo <= rng[name][0] and rng[name][1] <= hi, name  # the hull holds the paper's
        v = [f[name] for f in broad]
        assert lo <= min(v) and max(v) <= hi, name
        if name != "steps_per_orbit":  # the draws reach both ends of the range
            assert min(v) < lo + 0.1 * (hi - lo) and max(v) > hi - 0.1 * (hi - lo), name
    assert out_of_distribution(sample_scenario(3, 0, distribution="broad"),
                               ("waypointer",)) == []


@pytest.mark.parametrize("name", ["waypointer-weighted", "waypointer-unweighted"])
def test_waypointer_ranges_match_its_model_card(name):
    card = json.loads((shipped_model_dir(name) / "model_card.json").read_text())
    ds = card["dataset"]
    dists = tuple((p["config"] or {}).get("distribution", "paper")
                  for p in ds.get("parts") or [ds])
    assert dists == TRAINING_DISTRIBUTIONS["waypointer"]


@pytest.mark.parametrize(("update", "features"), [
    ({"r_koz_m": 60.0}, {"r_koz"}), ({"beta": 3.0}, {"beta"}),
    ({"dt_s": 60.0}, {"steps_per_orbit"}),
    ({"r_koz_m": 10.0, "beta": 0.5}, {"r_koz", "beta"}),
])
def test_every_feature_outside_is_named(update, features):
    sc = default_scenario().model_copy(update=update)
    got = out_of_distribution(sc, ("reasoner",))
    assert {(o.stage, o.feature) for o in got} == {("reasoner", f) for f in features}
    for o in got:
        assert not o.lo <= o.value <= o.hi
        assert o.feature in o.message() and f"{o.lo:.6g}" in o.message()


def test_chief_and_start_features():
    sc = default_scenario()
    chief = sc.chief.model_copy(update={"a_m": sc.chief.a_m + 800e3, "i_deg": 97.8,
                                        "e": 0.01})
    x0 = np.asarray(sc.x0_roe_m) + np.array([3.0, 0, 0, 0, 4.0, 0])  # 5 m off domain b
    moved = sc.model_copy(update={"chief": chief, "x0_roe_m": x0.tolist()})
    got = out_of_distribution(moved, ("reasoner",))
    assert [o.feature for o in got] == ["chief_altitude", "chief_inclination",
                                        "chief_eccentricity", "steps_per_orbit", "x0_offset"]
    # da 3 m off against a navigation std of 1e-4 per metre of its ~190 m range
    assert got[-1].value == pytest.approx(3.0 / (1e-4 * x0_range_m(moved)), rel=1e-9)
    # the waypointer's broad training covers the orbit; dt kept at 900 s is outside
    got = out_of_distribution(moved, ("waypointer",))
    assert [o.feature for o in got] == ["steps_per_orbit", "x0_offset"]
    far = sc.model_copy(update={"chief": sc.chief.model_copy(update={
        "a_m": sc.chief.a_m + 2000e3}), "r_koz_m": 150.0,
        "x0_roe_m": [3.75 * v for v in sc.x0_roe_m]})  # in the domains scaled for 150 m
    assert [o.feature for o in out_of_distribution(far, ("waypointer",))] == [
        "chief_altitude", "steps_per_orbit", "r_koz"]


class _Stage:
    def __init__(self, name):
        self.name = name


def test_only_used_learned_stages_warn():
    sc = default_scenario().model_copy(update={"r_koz_m": 150.0})
    n, h = _Stage("neural"), _Stage("heuristic")
    assert {o.stage for o in learned_out_of_distribution(sc, n, n, None, None)} == {
        "reasoner", "waypointer"}
    assert {o.stage for o in learned_out_of_distribution(sc, h, n, None, None)} == {
        "waypointer"}
    assert learned_out_of_distribution(sc, n, n, object(), object()) == []
    assert learned_out_of_distribution(sc, h, h, None, None) == []


def test_plan_warns_and_records(tmp_path):
    sc = default_scenario().model_dump(mode="json", by_alias=True)
    sc["r_koz_m"] = 8.0
    path = tmp_path / "sc.json"
    path.write_text(json.dumps(sc))
    out = tmp_path / "out"
    res = CliRunner().invoke(app, ["plan", "--scenario", str(path), "--out", str(out),
                                   "--reasoning", "heuristic", "--waypointer", "neural",
                                   "--search", "1", "--mc", "0", "--no-verify",
                                   "--no-figures"],
                             catch_exceptions=False)
    assert res.exit_code == 0, res.stderr
    warn = [ln for ln in res.stderr.splitlines() if ln.startswith("warning:")]
    assert warn == ["warning: waypointer: r_koz = 8 m is outside the training range "
                    "[10, 100] m; results may degrade (docs/RESULTS.md, generalisation)"]
    run = json.loads((out / "run.json").read_text())
    assert run["out_of_distribution"] == [{"stage": "waypointer", "feature": "r_koz",
                                           "value": 8.0, "range": [10.0, 100.0],
                                           "unit": "m"}]
    res = CliRunner().invoke(app, ["plan", "--scenario", "default", "--out",
                                   str(tmp_path / "o2"), "--reasoning", "heuristic",
                                   "--waypointer", "neural", "--search", "1", "--mc", "0",
                                   "--no-verify", "--no-figures"],
                             catch_exceptions=False)
    assert res.exit_code == 0 and "warning:" not in res.stderr
    assert json.loads((tmp_path / "o2" / "run.json").read_text())["out_of_distribution"] == []


def test_eccentricity_range_is_what_the_stm_cannot_tell_apart():
    # the reasoner's e range ends where the STM's effect of e reaches half the prompt's
    # x0 resolution (learning.distribution docstring): sharp to 5 %
    assert eccentricity_effect_m(REASONER_ECCENTRICITY_MAX) <= X0_RESOLUTION_M
    assert eccentricity_effect_m(REASONER_ECCENTRICITY_MAX * 1.05) > X0_RESOLUTION_M
    lo, hi = next((r.lo, r.hi) for r in TRAINING_RANGES["reasoner"]
                  if r.name == "chief_eccentricity")
    assert (lo, hi) == (0.0, REASONER_ECCENTRICITY_MAX)
    assert lo <= DEFAULT_CHIEF["e"] <= hi


def test_real_iss_tle_and_state_starts_are_not_warned():
    # the README's own TLE chief (mean e 1.44e-3), and the default scenario's start given
    # as an RTN state from the linear map (x0 resolves 9 cm off domain b, 1.2 nav sigma)
    assert out_of_distribution(load_scenario(EXAMPLES / "tle_case.json")) == []
    sc = default_scenario()
    y = rtn_map(chief_elements(sc.chief), np.array([0.0]))[0] @ np.asarray(sc.x0_roe_m)
    data = {"schema": "intentguide.scenario/1", "chief": {"form": "mean", **DEFAULT_CHIEF},
            "deputy": {"form": "rtn", "r_m": y[:3].tolist(), "v_mps": y[3:].tolist()},
            "r_koz_m": 30.0, "beta": 1.0, "mission": "circumnavigation"}
    rtn = resolve_scenario(data)
    assert float(np.min(distances(np.asarray(rtn.x0_roe_m)))) > 0.05  # off the box
    assert 0.5 < scenario_features(rtn)["x0_offset"] < 3.0
    assert out_of_distribution(rtn) == []
    # a start 1 m off in da is 50 navigation sigmas: still named
    far = rtn.model_copy(update={"x0_roe_m": [1.0, *rtn.x0_roe_m[1:]]})
    assert [o.feature for o in out_of_distribution(far, ("reasoner",))] == ["x0_offset"]
