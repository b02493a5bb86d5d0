"""The generalisation study: the shifted scenarios are what their row says (checked
against an independent Kepler period and the domain geometry), the table is a
recomputation of its per-case file, a run resumes and extends, bad input is one line."""

from __future__ import annotations

import json
import math

import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from intentguide.astro.constants import MU_M3PS2, N_MAX, R_E_M
from intentguide.errors import InputError
from intentguide.eval.generalisation import (
    ROWS,
    SHIFTS,
    SPEC,
    START_OFFSET_M,
    _ood_cell,
    evaluate_generalisation,
    shifted_scenario,
    summarize,
)
from intentguide.learning.distribution import out_of_distribution
from intentguide.scenario.admissibility import check_plan
from intentguide.scenario.domains import distances
from intentguide.scenario.heuristics import heuristic_plan
from intentguide.scenario.sampling import sample_scenario
from intentguide.schemas import DEFAULT_CHIEF, json_safe
from intentguide.seeds import stream_rng

SEED = 1515
PAPER_STEPS_PER_ORBIT = 2 * math.pi * math.sqrt(DEFAULT_CHIEF["a_m"] ** 3 / MU_M3PS2) / 900.0


@pytest.mark.parametrize("alt_km", [400.0, 700.0, 1200.0])
def test_altitude_rows_derive_dt_from_the_period(alt_km):
    for i in range(3):
        sc = shifted_scenario(SEED, i, f"alt_{alt_km:.0f}km")
        a = R_E_M + 1e3 * alt_km
        assert sc.chief.a_m == pytest.approx(a)
        period = 2 * math.pi * math.sqrt(a**3 / MU_M3PS2)  # Kepler, no J2
        assert period / sc.dt_s == pytest.approx(PAPER_STEPS_PER_ORBIT, rel=1e-9)
        plan = heuristic_plan(sc, stream_rng(SEED, i, 1))
        check_plan(sc, plan)  # the phase windows still fit N_max
        assert round(plan.tf_s / sc.dt_s) <= N_MAX


def test_other_rows_change_only_their_feature():
    for i in range(3):
        base = sample_scenario(SEED, i)
        for row, s in SHIFTS.items():
            if s.distribution != "paper":
                continue
            sc = shifted_scenario(SEED, i, row)
            assert sc.mission == base.mission and sc.intent == base.intent
            assert sc.r_koz_m == (s.r_koz_m or base.r_koz_m)
            assert sc.beta == (s.beta or base.beta)
            if s.i_deg is not None:
                assert sc.chief.i_deg == s.i_deg and sc.chief.a_m == base.chief.a_m
            if s.e is not None:
                assert sc.chief.e == s.e and sc.chief.i_deg == base.chief.i_deg
            if row == "paper":
                assert sc == base
        off = shifted_scenario(SEED, i, "x0_off_5m")
        assert min(distances(off.x0_roe_m)) == pytest.approx(START_OFFSET_M)
        assert min(distances(base.x0_roe_m)) < 1e-9


def test_rows_name_their_out_of_distribution_feature():
    # the reasoner was trained on the paper's distribution only; the waypointer on the
    # paper's and the broad one, which covers every orbit, r_koz and beta row; e = 1e-3
    # is inside the reasoner's range (an STM effect below the prompt's x0 resolution)
    want = {"paper": set(), "inc_51.6deg": set(), "alt_400km": {"chief_altitude"},
            "alt_1200km": {"chief_altitude"}, "inc_0.5deg": {"chief_inclination"},
            "ecc_0.001": set(), "ecc_0.01": {"chief_eccentricity"},
            "rkoz_10m": {"r_koz"}, "rkoz_100m": {"r_koz"}, "beta_3": {"beta"},
            "x0_off_5m": {"x0_offset"}}
    for row, feats in want.items():
        sc = shifted_scenario(SEED, 0, row)
        assert {o.feature for o in out_of_distribution(sc, ("reasoner",))} == feats, row
        wp = {o.feature for o in out_of_distribution(sc, ("waypointer",))}
        assert wp == (feats & {"x0_offset"}), row


def test_ood_cell_groups_by_stage():
    assert _ood_cell([]) == "-"
    assert _ood_cell(["reasoner:beta", "reasoner:r_koz", "waypointer:r_koz"]) == (
        "W: r_koz; R: beta, r_koz")


def _row(row, case, wh, wn, fh, fn, th, tn):
    rw = {"index": case, "row": row, "case": case, "mission": "flyby", "intent": [],
          "ood": [], "dec_heuristic__status": "converged", "dec_neural__status": "converged",
          "dec_heuristic__top1": th, "dec_neural__top1": tn}
    for w, st, f in (("heuristic", wh, fh), ("neural", wn, fn)):
        ok = st == "converged"
        rw.update({f"wp_{w}__status": st, f"wp_{w}__verified": True if ok else None,
                   f"wp_{w}__fuel_mps": f if ok else None,
                   f"wp_{w}__reward": -100 * f if ok else None})
    return rw


def test_summary_is_a_recomputation():
    rows = [_row("r", 0, "converged", "converged", 0.1, 0.2, True, False),
            _row("r", 1, "converged", "max_iterations", 0.1, 0.3, True, True),
            _row("r", 2, "converged", "converged", 0.2, 0.1, False, False),
            _row("r", 3, "infeasible", "converged", 0.2, 0.1, False, False)]
    s = summarize(pa.Table.from_pylist(rows, schema=SPEC.schema))["r"]
    assert s["wp_heuristic_scp_success"]["k"] == 3 and s["wp_neural_scp_success"]["k"] == 3
    lo, hi = s["wp_neural_scp_success"]["ci95"]
    p, n, z = 0.75, 4, 1.96  # Wilson score interval, recomputed
    c = (p + z * z / (2 * n)) / (1 + z * z / n)
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    assert (lo, hi) == pytest.approx((100 * (c - h), 100 * (c + h)))
    assert s["both_converged"] == 2
    assert s["fuel_ratio_median"] == pytest.approx((2.0 + 0.5) / 2)
    assert s["reward_diff_mean"] == pytest.approx((-10 + 10) / 2)
    assert s["dec_heuristic_top1"]["k"] == 2 and s["dec_neural_top1"]["k"] == 1
    assert s["degrades"] == ["waypointer", "reasoner"]  # 75 % < 95 %; 1 win < 2 wins


@pytest.mark.slow
def test_run_resumes_and_extends(tmp_path):
    rows = ("paper", "rkoz_100m", "x0_off_5m")
    res = evaluate_generalisation(1, SEED, tmp_path, rows=rows, search=2, shard_cases=1)
    table = pq.read_table(tmp_path / "per_case.parquet")
    assert table.num_rows == 3
    stored = json.loads((tmp_path / "generalisation.json").read_text())["rows"]
    assert json_safe(summarize(table)) == stored
    assert set(res["rows"]) == set(rows)
    off = res["rows"]["x0_off_5m"]  # main has no start-state tolerance: x0 in no domain
    assert off["wp_neural_scp_success"]["k"] == 0
    assert "waypointer:x0_offset" in off["ood"]
    md = (tmp_path / "generalisation.md").read_text().splitlines()
    assert "| R: r_koz |" in next(ln for ln in md if ln.startswith("| rkoz_100m |"))
    first = (tmp_path / "cases" / "shard-00000.parquet").read_bytes()
    res2 = evaluate_generalisation(2, SEED, tmp_path, rows=rows, search=2, shard_cases=1)
    assert res2["rows"]["paper"]["cases"] == 2
    assert (tmp_path / "cases" / "shard-00000.parquet").read_bytes() == first  # kept


def test_cli_bad_rows_is_one_line(tmp_path):
    from typer.testing import CliRunner

    from intentguide.cli import app

    out = tmp_path / "o"
    res = CliRunner().invoke(app, ["evaluate", "generalisation", "--out", str(out),
                                   "--rows", "paper,mars"], catch_exceptions=False)
    assert res.exit_code == 2
    assert res.stderr.splitlines() == [res.stderr.strip()]
    assert res.stderr.startswith("error: --rows") and "mars" in res.stderr
    assert not out.exists()


def test_all_rows_are_known():
    assert len(ROWS) == 15 and ROWS[0] == "paper" and ROWS[-1] == "broad"


def test_broad_row_is_the_broad_sampler():
    for i in range(3):
        assert shifted_scenario(SEED, i, "broad") == sample_scenario(SEED, i,
                                                                     distribution="broad")


def test_unsafe_starts_are_counted_and_left_out_of_the_rates(monkeypatch):
    from intentguide.eval import generalisation as gen
    from intentguide.eval.generalisation import START_UNSAFE, evaluate_case, shifted_scenario
    from intentguide.safety.start import check_start_clear
    from intentguide.scenario.context import chief_elements
    from intentguide.scenario.sampling import sample_scenario

    def clear(sc):
        try:
            check_start_clear(sc, chief_elements(sc.chief))
        except InputError:
            return False
        return True

    # the r_koz = 100 m row scales x0 with the domains: its starts stay clear
    assert all(clear(shifted_scenario(SEED, i, "rkoz_100m")) for i in range(40))
    # without the scaling (r_koz 100 m under a Table-1 x0) a start drifts into the sphere
    unsafe = None
    for i in range(40):
        sc = sample_scenario(SEED, i).model_copy(update={"r_koz_m": 100.0})
        if not clear(sc):
            unsafe = sc
            break
    assert unsafe is not None
    monkeypatch.setattr(gen, "shifted_scenario", lambda *_: unsafe)
    out = evaluate_case(SEED, "rkoz_100m", 0, 2)
    assert {out[k] for k in out if k.endswith("__status")} == {START_UNSAFE}
    rows = [_row("r", 0, "converged", "converged", 0.1, 0.2, True, False),
            {**_row("r", 1, START_UNSAFE, START_UNSAFE, 0.1, 0.2, False, False),
             "dec_heuristic__status": START_UNSAFE, "dec_neural__status": START_UNSAFE}]
    s = summarize(pa.Table.from_pylist(rows, schema=SPEC.schema))["r"]
    assert (s["cases"], s["start_unsafe"]) == (1, 1)
    assert s["wp_neural_scp_success"]["n"] == 1 and s["wp_neural_scp_success"]["k"] == 1


def test_input_errors_survive_a_process_boundary():
    import pickle

    err = pickle.loads(pickle.dumps(InputError("scenario.x0_roe_m", "is unsafe")))
    assert isinstance(err, InputError) and (err.field, err.expected, str(err)) == (
        "scenario.x0_roe_m", "is unsafe", "scenario.x0_roe_m: is unsafe")
