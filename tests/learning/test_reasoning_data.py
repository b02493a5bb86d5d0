"""The reasoning dataset: candidates, rollouts and derived examples are deterministic and
resumable; `reasoning-data` on 3 scenarios with the heuristic waypointer."""

from __future__ import annotations

import itertools
import json
import shutil
import threading
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

import pytest
from typer.testing import CliRunner

from intentguide.cli import app
from intentguide.data.reasoning import (
    ROLLOUTS_SPEC,
    RolloutsConfig,
    candidate_rng,
    generate_rollouts,
    read_rollouts,
    sample_candidates,
    scenario_from_row,
)
from intentguide.errors import InputError
from intentguide.learning.reasoning.examples import (
    INTENT_ORDERS,
    ExamplesConfig,
    derive_examples,
    intent_indices,
    read_examples,
)
from intentguide.learning.reasoning.prompt import (
    parse_answer,
    parse_user_message,
    scenario_user_message,
)
from intentguide.metrics.ranking import lexicographic_best
from intentguide.scenario.admissibility import check_plan
from intentguide.scenario.sampling import sample_scenario
from intentguide.schemas import Plan

SCP = {"max_iterations": 15}
ARGS = ["reasoning-data", "--scenarios", "3", "--seed", "3", "--waypointer", "heuristic",
        "--max-iterations", "15", "--shard-size", "2", "--labels", "paper"]


def run(*args):
    return CliRunner().invoke(app, [str(a) for a in args], catch_exceptions=False)


def args_with(option, value):
    """ARGS with the value of `option` replaced."""
    i = ARGS.index(option)
    return [*ARGS[:i + 1], value, *ARGS[i + 2:]]


@pytest.mark.parametrize("i", range(8))
def test_candidates_are_distinct_admissible_and_seeded(i):
    sc = sample_scenario(0, i)
    a = sample_candidates(sc, candidate_rng(0, i))
    assert a == sample_candidates(sc, candidate_rng(0, i))
    assert len({(s.b_seq, n) for s, n in a}) == 4
    for spec, n in a:
        check_plan(sc, Plan(tf_s=n * sc.dt_s, b_seq=list(spec.b_seq)))


@pytest.fixture(scope="module")
def cli_runs(tmp_path_factory):
    d = tmp_path_factory.mktemp("rdata")
    a, b = d / "a", d / "b"
    ra = run(*ARGS, "--out", a)
    assert ra.exit_code == 0, ra.stderr
    rb = run(*ARGS, "--out", b)
    assert rb.exit_code == 0, rb.stderr
    return a, b, ra


def test_reasoning_data_is_deterministic(cli_runs):
    a, b, res = cli_runs
    assert "rollouts: 3 scenarios (3 new)" in res.stdout
    ma = json.loads((a / "rollouts" / "manifest.json").read_text())
    mb = json.loads((b / "rollouts" / "manifest.json").read_text())
    assert ma["complete"] and ma["content_hash"] == mb["content_hash"]
    assert [e["rows"] for e in ma["shards"]] == [2, 1]
    ea = json.loads((a / "examples" / "manifest.json").read_text())
    eb = json.loads((b / "examples" / "manifest.json").read_text())
    assert [e["sha256"] for e in ea["shards"]] == [e["sha256"] for e in eb["shards"]]
    assert ea["config"]["rollouts_content_hash"] == ma["content_hash"]
    st = ea["stats"]
    assert st["examples"] + st["dropped_no_converged"] == 3 * 24


def test_examples_match_the_rollouts(cli_runs):
    a, _, _ = cli_runs
    table, _ = read_rollouts(a / "rollouts")
    rollouts = {r["index"]: r for r in table.to_pylist()}
    rows, m = read_examples(a)
    assert len(rows) == m["stats"]["examples"]
    for r in rows:
        ro = rollouts[r["scenario_index"]]
        assert r["intent"] == list(INTENT_ORDERS[r["intent_index"]])
        cands = [{"status": s, "metrics": {"fuel_mps": f, "time_s": t, "observation": o,
                                           "safety_margin_m": g}}
                 for s, f, t, o, g in zip(ro["cand_status"], ro["cand_fuel_mps"],
                                          ro["cand_time_s"], ro["cand_observation"],
                                          ro["cand_safety_margin_m"], strict=True)]
        assert r["choice"] == lexicographic_best(cands, r["intent"])
        assert r["b_seq"] == ro["cand_b_seq"][r["choice"]]
        assert r["tf_s"] == ro["cand_tf_s"][r["choice"]]
        p = parse_answer(r["answer"])
        assert (p.reason, p.tf_s, list(p.b_seq)) == (r["reason"], r["tf_s"], r["b_seq"])
        u = parse_user_message(r["user"])
        assert list(u.intent) == r["intent"] and u.mission == ro["mission"]
        sc = scenario_from_row(ro)
        # layout 2: the chief's mean argument of latitude, as the decoder renders it
        assert u.u0_deg == round((sc.chief.argp_deg + sc.chief.mean_anomaly_deg) % 360) % 360
        assert r["user"] == scenario_user_message(sc, r["intent"])
        assert check_plan(sc, Plan(tf_s=r["tf_s"], b_seq=r["b_seq"])).start == ro["domain"]
    splits = {}
    for r in rows:
        splits.setdefault(r["scenario_index"], set()).add(r["split"])
    assert all(len(s) == 1 for s in splits.values())  # split by scenario


def test_rerun_resumes_and_a_different_config_is_refused(cli_runs):
    a, _, _ = cli_runs
    res = run(*ARGS, "--out", a)
    assert res.exit_code == 0 and "(0 new)" in res.stdout
    bad = run(*args_with("--max-iterations", 14), "--out", a)
    assert bad.exit_code == 2 and "different config (scp.max_iterations)" in bad.stderr


def test_rollouts_grow_and_cut_in_place_to_the_fresh_content(tmp_path, cli_runs):
    """A config that differs only in the scenario count keeps the shards that stay whole
    and gives the content of a fresh run of the new count (each row depends on its index
    only); the run log records the change."""
    a, _, _ = cli_runs
    ref3 = json.loads((a / "rollouts" / "manifest.json").read_text())["content_hash"]
    out = tmp_path / "r"
    cfg = RolloutsConfig(scenarios=2, seed=3, shard_size=2, waypointer="heuristic", scp=SCP)
    fresh2 = generate_rollouts(out, cfg).manifest["content_hash"]
    grown = generate_rollouts(out, cfg.model_copy(update={"scenarios": 3}))
    assert grown.kept_shards == [0] and grown.new_shards == [1]
    assert grown.manifest["content_hash"] == ref3 and grown.manifest["count"] == 3
    assert grown.manifest["runs"][-1]["grown_from"] == 2
    cut = generate_rollouts(out, cfg)
    assert cut.kept_shards == [0] and cut.new_shards == []
    assert cut.manifest["content_hash"] == fresh2 and cut.manifest["count"] == 2
    assert sorted(p.name for p in out.glob("shard-*")) == ["shard-00000.parquet"]
    assert len(read_rollouts(out)[0]) == 2
    # through the CLI: the 3-scenario directory grown to 4 keeps shard 0, redoes shard 1
    out4 = tmp_path / "cli"
    shutil.copytree(a, out4)
    res = run(*args_with("--scenarios", 4), "--out", out4)
    assert res.exit_code == 0, res.stderr
    got, ref = read_rollouts(out4 / "rollouts")[0], read_rollouts(a / "rollouts")[0]
    assert got.column("index").to_pylist() == [0, 1, 2, 3]
    assert (ROLLOUTS_SPEC.content_hash(got.slice(0, 3))
            == ROLLOUTS_SPEC.content_hash(ref))


def test_interrupted_rollouts_resume_to_the_same_content(tmp_path, cli_runs):
    a, _, _ = cli_runs
    cfg = RolloutsConfig(scenarios=3, seed=3, shard_size=2, waypointer="heuristic", scp=SCP)
    out = tmp_path / "r"
    generate_rollouts(out, cfg)
    (out / "shard-00001.parquet").unlink()  # as if killed before the last shard
    rep = generate_rollouts(out, cfg)
    assert rep.new_shards == [1] and rep.kept_shards == [0]
    ref = json.loads((a / "rollouts" / "manifest.json").read_text())
    assert rep.manifest["content_hash"] == ref["content_hash"]


def test_rollouts_finished_out_of_order_give_the_same_content(tmp_path, cli_runs,
                                                               monkeypatch):
    from intentguide.data import backends

    def reversed_run(self, fn, tasks):
        yield from reversed([fn(*t) for t in tasks])

    monkeypatch.setattr(backends.LocalBackend, "run", reversed_run)
    a, _, _ = cli_runs
    cfg = RolloutsConfig(scenarios=3, seed=3, shard_size=2, waypointer="heuristic", scp=SCP)
    rep = generate_rollouts(tmp_path / "r", cfg)
    assert rep.new_shards == [0, 1]
    ref = json.loads((a / "rollouts" / "manifest.json").read_text())
    assert rep.manifest["content_hash"] == ref["content_hash"]


def test_prompt_layout_1_rederives_the_papers_lines(tmp_path, cli_runs):
    a, _, _ = cli_runs
    out = tmp_path / "p1"
    shutil.copytree(a, out)
    res = run(*ARGS, "--out", out, "--prompt-layout", "1")
    assert res.exit_code == 0, res.stderr
    assert "rollouts: 3 scenarios (0 new)" in res.stdout  # the rollouts are kept
    rows, m = read_examples(out)
    assert m["config"]["prompt"] == 1
    assert rows and all("chief_u0_deg" not in r["user"] for r in rows)
    assert all(parse_user_message(r["user"]).u0_deg is None for r in rows)
    bad = run(*ARGS, "--out", tmp_path / "x", "--prompt-layout", "3")
    assert bad.exit_code == 2 and "--prompt-layout" in bad.stderr
    assert not (tmp_path / "x").exists()


def test_intent_subsets_are_seeded():
    picks = intent_indices(0, 5, 6)
    assert picks == intent_indices(0, 5, 6) and len(set(picks)) == 6
    assert intent_indices(0, 5, 24) == list(range(24))
    assert len(set(map(tuple, (intent_indices(0, i, 6) for i in range(10))))) > 1
    assert len(list(itertools.permutations(range(4)))) == len(INTENT_ORDERS) == 24


def test_openai_annotator_through_the_cli(tmp_path, cli_runs):
    """Bad replies at first, then good ones; the fallbacks are counted in the manifest."""
    a, _, _ = cli_runs
    replies = ["nope"] * 3 + [json.dumps({"best_candidate_id": 0, "one_line_reason":
                                          "It seems to keep fuel use low."})] * 20
    served = []

    class H(BaseHTTPRequestHandler):
        def do_POST(self) -> None:  # noqa: N802
            self.rfile.read(int(self.headers["Content-Length"]))
            served.append(1)
            content = replies.pop(0) if replies else "nope"
            data = json.dumps({"choices": [{"message": {"content": content}}]}).encode()
            self.send_response(200)
            self.send_header("Content-Length", str(len(data)))
            self.end_headers()
            self.wfile.write(data)

        def log_message(self, *args: object) -> None:
            pass

    httpd = ThreadingHTTPServer(("127.0.0.1", 0), H)
    t = threading.Thread(target=httpd.serve_forever, daemon=True)
    t.start()
    try:
        url = f"http://127.0.0.1:{httpd.server_address[1]}/v1"
        cfg = ExamplesConfig(seed=3, intents_per_scenario=2, annotator="openai",
                             openai_base_url=url, openai_model="m")
        m = derive_examples(a / "rollouts", tmp_path / "ex", cfg)
    finally:
        httpd.shutdown()
        httpd.server_close()
        t.join(timeout=5)
    st = m["stats"]
    assert st["openai_fallbacks"] == 1 and st["annotator_openai"] == st["examples"] - 1
    assert st["requests"] == len(served) <= 3 + 6


def test_bad_options_exit_2(tmp_path):
    res = CliRunner().invoke(app, [str(x) for x in ARGS] + ["--out", str(tmp_path / "x"),
                                                             "--annotator", "openai"])
    assert res.exit_code == 2 and "--annotator" in res.stderr
    res = CliRunner().invoke(app, [str(x) for x in ARGS] + ["--out", str(tmp_path / "x"),
                                                             "--intents-per-scenario", "25"])
    assert res.exit_code == 2 and "--intents-per-scenario" in res.stderr
    for flag, value in (("--labels", "best"), ("--tf-grid", "0")):
        res = CliRunner().invoke(app, [str(x) for x in ARGS] + ["--out", str(tmp_path / "x"),
                                                                 flag, value])
        assert res.exit_code == 2 and flag in res.stderr and "Traceback" not in res.stderr
    assert not (tmp_path / "x").exists()
    with pytest.raises(InputError, match="waypointer_sha256"):
        generate_rollouts(tmp_path / "y", RolloutsConfig(scenarios=1, seed=0))


def test_new_intent_subset_rederives_examples_only(tmp_path, cli_runs):
    a, _, _ = cli_runs
    d = tmp_path / "copy"
    shutil.copytree(a, d)
    res = run(*ARGS, "--out", d, "--intents-per-scenario", "5")
    assert res.exit_code == 0, res.stderr
    assert "(0 new)" in res.stdout
    m = json.loads((d / "examples" / "manifest.json").read_text())
    assert m["config"]["intents_per_scenario"] == 5
    assert m["stats"]["examples"] + m["stats"]["dropped_no_converged"] == 3 * 5


def _strict_reference(cands, intent):
    """Brute force: the converged candidate whose oriented metric tuple (intent order,
    zero observation steps worst) is largest, ties to the lowest index."""
    sense = {"fuel": ("fuel_mps", -1), "time": ("time_s", -1),
             "observation": ("observation", 1), "safety_margin": ("safety_margin_m", 1)}

    def key(i):
        m = cands[i]["metrics"]
        out = []
        for name in intent:
            k, s = sense[name]
            out.append(-float("inf") if name == "observation" and m["observation_steps"] == 0
                       else s * m[k])
        return (*out, -i)
    ok = [i for i, c in enumerate(cands) if c["status"] == "converged"]
    return max(ok, key=key) if ok else None


def test_grid_labels_are_the_strict_best_of_the_whole_grid(tmp_path):
    from intentguide.data.reasoning import candidates_of
    from intentguide.scenario.admissibility import tf_grid

    args = [a for a in ARGS if a not in ("--labels", "paper")]
    res = run(*args[:2], "2", *args[3:], "--tf-grid", "4", "--out", tmp_path / "g")
    assert res.exit_code == 0, res.stderr
    table, m = read_rollouts(tmp_path / "g" / "rollouts")
    assert m["config"]["candidate_set"] == "grid" and m["config"]["tf_grid"] == 4
    rollouts = {r["index"]: r for r in table.to_pylist()}
    for r in rollouts.values():
        grid = tf_grid(scenario_from_row(r), 4)
        assert [(tuple(b), t) for b, t in zip(r["cand_b_seq"], r["cand_tf_s"], strict=True)] \
            == [(s.b_seq, n * r["dt_s"]) for s, n in grid]
        assert len({b for b, _ in grid}) == len({s.b_seq for s, _ in grid}) >= 2
    rows, em = read_examples(tmp_path / "g")
    assert em["config"]["selection"] == "strict" and len(rows) == 2 * 24
    for r in rows:
        cands = candidates_of(rollouts[r["scenario_index"]])
        assert r["choice"] == _strict_reference(cands, r["intent"]) == r["rule_choice"]
        assert (r["b_seq"], r["tf_s"]) == (cands[r["choice"]]["b_seq"],
                                           cands[r["choice"]]["tf_s"])


@pytest.mark.parametrize("i", range(10))
def test_tf_grid_spans_each_sequence_and_is_admissible(i):
    from intentguide.learning.reasoning.propose import admissible_answers
    from intentguide.scenario.admissibility import tf_grid

    sc = sample_scenario(12, i)
    answers = admissible_answers(sc)
    for per in (1, 2, 6, 200):
        grid = tf_grid(sc, per)
        assert len(set(grid)) == len(grid)
        for spec in {a.spec for a in answers}:
            ns = [a.n_steps for a in answers if a.spec == spec]
            got = [n for s, n in grid if s == spec]
            assert got == sorted(got) and len(got) == min(per, len(ns))
            assert set(got) <= set(ns)
            if per >= 2:
                assert (got[0], got[-1]) == (min(ns), max(ns))
    with pytest.raises(InputError, match="tf_grid"):
        tf_grid(sc, 0)
