"""The reasoning model: a tiny model trains and its loss falls; constrained decoding of an
untrained model is admissible for every start domain and mission; model directories are
checked on load; the `neural` reasoner gives a Plan."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest

from intentguide.data.reasoning import candidate_rng, sample_candidates
from intentguide.errors import InputError
from intentguide.learning.reasoning.annotate import RuleAnnotator
from intentguide.learning.reasoning.config import ReasonerTrainConfig
from intentguide.learning.reasoning.examples import ExamplesConfig, derive_row
from intentguide.scenario.admissibility import check_plan, x0_domain
from intentguide.scenario.domains import sample_in_domain
from intentguide.scenario.missions import DEFAULT_PERIOD_S, admissible_sequences
from intentguide.scenario.sampling import sample_scenario
from intentguide.schemas import DEFAULT_CHIEF, SCENARIO_SCHEMA, Scenario
from intentguide.vocab import DOMAINS, METRICS, MISSIONS

pytest.importorskip("torch")
pytest.importorskip("transformers")

TINY = dict(hidden=32, layers=2, heads=4, kv_heads=2, ffn=64, vocab_size=1024,
            max_positions=512, batch_size=8, lr=1e-2, warmup_steps=3, time_budget_min=None,
            threads=1, eval_examples=0, max_reason_tokens=12)


def synthetic_rollout(seed: int, i: int) -> dict:
    """A rollout row with made-up metrics (no SCP): for tests of what comes after."""
    sc = sample_scenario(seed, i)
    cands = sample_candidates(sc, candidate_rng(seed, i))
    rng = np.random.default_rng([seed, i])
    n = len(cands)
    return {"index": i, "seed": seed, "mission": sc.mission,
            "chief_mean_anomaly_deg": sc.chief.mean_anomaly_deg, "r_koz_m": sc.r_koz_m,
            "beta": sc.beta, "dt_s": sc.dt_s, "x0_roe_m": list(sc.x0_roe_m),
            "domain": x0_domain(sc), "cand_b_seq": [list(s.b_seq) for s, _ in cands],
            "cand_tf_s": [k * sc.dt_s for _, k in cands], "cand_status": ["converged"] * n,
            "cand_iterations": [3] * n, "cand_fuel_mps": list(rng.uniform(0.01, 0.2, n)),
            "cand_time_s": [k * sc.dt_s for _, k in cands],
            "cand_observation": list(-rng.uniform(5, 100, n)),
            "cand_observation_steps": [4] * n,
            "cand_safety_margin_m": list(rng.uniform(0, 30, n)), "cand_diagnosis": [""] * n,
            "cand_wall_s": [0.0] * n}


def synthetic_examples(n_scenarios: int = 3, per: int = 17, seed: int = 2) -> list[dict]:
    cfg = ExamplesConfig(seed=seed, intents_per_scenario=per)
    rows = []
    for i in range(n_scenarios):
        rows += derive_row(synthetic_rollout(seed, i), cfg, RuleAnnotator())[0]
    return rows


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    """A tiny model trained 40 steps on ~50 examples (all in the train split)."""
    from intentguide.learning.reasoning.train import train_on_rows

    rows = synthetic_examples()
    for r in rows:
        r["split"] = "train"
    rows[0] = dict(rows[0], split="val")
    out = tmp_path_factory.mktemp("reasoner") / "tiny"
    cfg = ReasonerTrainConfig(max_steps=40, **{**TINY, "eval_examples": 2, "eval_every": 10})
    rows[1] = dict(rows[1], split="test")
    rows[2] = dict(rows[2], split="test")
    card = train_on_rows(rows, out, cfg)
    return out, card, rows


def test_tiny_model_trains_and_its_loss_falls(trained):
    out, card, rows = trained
    assert len(rows) >= 50
    t = card["training"]
    assert t["steps"] == 40
    assert t["final_loss"] < 0.7 * t["first_loss"], t
    assert t["history"][0]["loss"] < t["first_loss"]  # mean of steps 1-25
    # early stopping: validation every 10 steps and at the end, the best weights kept
    assert [v["step"] for v in t["val_history"]] == [10, 20, 30, 40, 40]
    best = min(t["val_history"], key=lambda v: v["loss"])
    assert t["best_step"] == best["step"] and t["val"]["loss"] == pytest.approx(best["loss"])
    assert t["peak_rss_mb"] > 0 and t["s_per_step"] > 0
    names = {p.name for p in out.iterdir()}
    assert {"model.safetensors", "config.json", "tokenizer.json", "train_config.json",
            "model_card.json"} <= names
    assert json.loads((out / "train_config.json").read_text())["schema"] == \
        "intentguide.reasoner/1"
    saved = json.loads((out / "model_card.json").read_text())
    assert saved["eval"]["examples"] == 2 and saved["eval"]["admissible_constrained"] == 1.0
    assert "model.safetensors" in saved["files"]
    assert "Held-out (2 examples)" in (out / "README.md").read_text()
    # the prompt layout of its data (2: the chief's u0 line) is recorded and used on load
    from intentguide.learning.reasoning import NeuralReasoner
    from intentguide.learning.reasoning.model import card_prompt_version

    assert saved["model"]["prompt_version"] == 2 == card_prompt_version(saved)
    assert "prompt layout 2" in (out / "README.md").read_text()
    assert card_prompt_version({"model": {}}) == 1  # a card from before layouts: the paper's
    r = NeuralReasoner(out)
    assert r.decoder.prompt_version == 2
    sc = sample_scenario(2, 0)
    assert "chief_u0_deg = " in r.decoder.prompt_text(sc, list(METRICS))


def test_training_refuses_mixed_prompt_layouts(tmp_path):
    from intentguide.learning.reasoning.train import train_on_rows

    rows = synthetic_examples(2, 2)
    one = derive_row(synthetic_rollout(2, 5), ExamplesConfig(seed=2, intents_per_scenario=2,
                                                              prompt=1), RuleAnnotator())[0]
    for r in rows + one:
        r["split"] = "train"
    with pytest.raises(InputError, match="mixes prompt layouts"):
        train_on_rows(rows + one, tmp_path / "m", ReasonerTrainConfig(max_steps=1, **TINY))
    assert not (tmp_path / "m").exists()


def _scenario(mission, domain, rng):
    chief = dict(DEFAULT_CHIEF, mean_anomaly_deg=float(rng.uniform(0, 360)))
    return Scenario.model_validate({
        "schema": SCENARIO_SCHEMA, "chief": chief,
        "x0_roe_m": [float(v) for v in sample_in_domain(rng, domain)],
        "r_koz_m": 30.0, "beta": 1.0, "dt_s": 900.0, "mission": mission,
        "intent": list(METRICS)})


@pytest.fixture(scope="module")
def untrained():
    from intentguide.learning.reasoning.decode import Decoder
    from intentguide.learning.reasoning.model import build_default_model
    from intentguide.learning.reasoning.tokenizer import train_tokenizer

    rows = synthetic_examples(2, 3, seed=5)
    tok = train_tokenizer([t for r in rows for t in (r["system"], r["user"], r["answer"])], 400)
    model = build_default_model(tok, ReasonerTrainConfig(seed=3, max_steps=1, **TINY)).eval()
    return Decoder(model, tok, max_reason_tokens=12)


@pytest.mark.parametrize("every", [3, pytest.param(1, marks=pytest.mark.slow)])
def test_untrained_constrained_decoding_is_admissible_everywhere(untrained, every):
    """Every start domain x (any mission + 3 missions): the 16 cases in the slow suite, every
    third (each domain and each mission at least once) in the default one."""
    from intentguide.learning.reasoning.decode import check_answer
    from intentguide.learning.reasoning.prompt import parse_answer

    rng = np.random.default_rng(0)
    cases = 0
    seen: set[tuple[str | None, str]] = set()
    for mission in (None,) + MISSIONS:
        for domain in DOMAINS:
            if not admissible_sequences(mission, domain, period_s=DEFAULT_PERIOD_S,
                                        dt_s=900.0):
                continue
            sc = _scenario(mission, domain, rng)
            intent = list(rng.permutation(np.array(METRICS)))
            cases += 1
            if (cases - 1) % every:
                continue
            seen.add((mission, domain))
            d = untrained.decode(sc, intent)
            check_answer(sc, d)                  # parses, admissible, t_f in range
            plan = d.plan()
            assert check_plan(sc, plan).start == domain
            assert plan.source == "neural"
            assert parse_answer(d.text).reason == d.reason
            assert d.new_tokens <= 12 + len(d.text.split("\"tf\":")[1])  # reason + tail
    assert cases == 16  # 4 start domains x (any mission + 3 missions)
    assert {m for m, _ in seen} == {None, *MISSIONS}
    assert len({dom for _, dom in seen}) == 4


def test_untrained_unconstrained_decoding_is_reported(untrained):
    sc = _scenario("flyby", "b", np.random.default_rng(1))
    f = untrained.decode_free(sc, list(METRICS), max_new_tokens=20)
    assert f.problem is not None and f.problem.startswith(("malformed", "inadmissible"))
    assert f.new_tokens <= 20


def test_decoding_is_deterministic_and_uses_the_model(trained):
    from intentguide.learning.reasoning.reasoner import NeuralReasoner

    out, _, rows = trained
    r = NeuralReasoner(out)
    sc = sample_scenario(2, 0)
    a, b = r.plan(sc, list(METRICS)), r.plan(sc, list(METRICS))
    assert a == b and a.source == "neural"
    check_plan(sc, a)
    assert r.last.latency_s < 5.0


def test_the_pipeline_registry_names_the_neural_reasoner():
    from intentguide.learning.reasoning import neural_reasoner
    from intentguide.pipeline.stages import REASONERS

    assert REASONERS["neural"] is neural_reasoner


# --- model directories ---------------------------------------------------------------
def _copy(trained, tmp_path, name="m"):
    dst = tmp_path / name
    shutil.copytree(trained[0], dst)
    return dst


def test_load_round_trip(trained):
    from intentguide.learning.reasoning.model import load_reasoner

    loaded = load_reasoner(trained[0])
    assert loaded.config.hidden == 32 and len(loaded.tokenizer) == \
        loaded.model.get_input_embeddings().weight.shape[0]


def test_missing_and_empty_directories(tmp_path):
    from intentguide.learning.reasoning.model import load_reasoner

    with pytest.raises(InputError, match="is not a directory"):
        load_reasoner(tmp_path / "nope")
    with pytest.raises(InputError, match="train_config.json: is missing"):
        load_reasoner(tmp_path)


def test_corrupt_weights_are_detected(trained, tmp_path):
    from intentguide.learning.reasoning.model import load_reasoner

    d = _copy(trained, tmp_path)
    p = d / "model.safetensors"
    data = bytearray(p.read_bytes())
    data[-5] ^= 0xFF
    p.write_bytes(bytes(data))
    with pytest.raises(InputError, match="sha256 differs"):
        load_reasoner(d)


def test_truncated_weights_with_a_matching_card_fail_to_load(trained, tmp_path):
    from intentguide.learning.reasoning.model import load_reasoner, sha256_file

    d = _copy(trained, tmp_path)
    p = d / "model.safetensors"
    p.write_bytes(p.read_bytes()[:200])
    card = json.loads((d / "model_card.json").read_text())
    card["files"]["model.safetensors"] = sha256_file(p)
    (d / "model_card.json").write_text(json.dumps(card))
    with pytest.raises(InputError, match="model.safetensors: cannot be loaded"):
        load_reasoner(d)


def test_mismatched_tokenizer_is_detected(trained, tmp_path):
    from intentguide.learning.reasoning.model import load_reasoner
    from intentguide.learning.reasoning.tokenizer import train_tokenizer

    d = _copy(trained, tmp_path)
    other = train_tokenizer(["completely different text " * 20, "0123456789 {}[]"], 300)
    other.save_pretrained(d)
    with pytest.raises(InputError, match="do not belong together"):
        load_reasoner(d)


@pytest.mark.parametrize("edit, match", [
    (lambda c: {**c, "schema": "intentguide.reasoner/9"}, "schema intentguide.reasoner/1"),
    (lambda c: {**c, "hidden": "wide"}, "train_config.hidden"),
    (lambda c: "not json {", "not valid JSON"),
])
def test_bad_train_config(trained, tmp_path, edit, match):
    from intentguide.learning.reasoning.model import load_reasoner

    d = _copy(trained, tmp_path)
    cfg = json.loads((d / "train_config.json").read_text())
    new = edit(cfg)
    (d / "train_config.json").write_text(new if isinstance(new, str) else json.dumps(new))
    with pytest.raises(InputError, match=match):
        load_reasoner(d)


def test_lora_and_4bit_flags_are_checked():
    from pydantic import ValidationError

    from intentguide.learning.reasoning.model import load_base

    with pytest.raises(ValidationError, match="need `base_model`"):
        ReasonerTrainConfig(lora=True)
    with pytest.raises(ValidationError, match="needs `lora`"):
        ReasonerTrainConfig(base_model="x", load_in_4bit=True)
    import importlib.util

    if importlib.util.find_spec("bitsandbytes") is None:
        with pytest.raises(InputError, match="bitsandbytes"):
            load_base(ReasonerTrainConfig(base_model="/nonexistent", lora=True,
                                          load_in_4bit=True))
    with pytest.raises(InputError, match="^base_model: "):
        load_base(ReasonerTrainConfig(base_model="/nonexistent/model", lora=True))


def test_lora_on_a_local_base_trains_and_reloads(trained, tmp_path):
    """The pretrained-model path (from_pretrained of a local dir + peft LoRA q/v)."""
    from intentguide.learning.reasoning.model import load_reasoner
    from intentguide.learning.reasoning.train import train_on_rows

    out, _, rows = trained
    base = tmp_path / "base"
    loaded = load_reasoner(out)
    loaded.model.save_pretrained(base)
    loaded.tokenizer.save_pretrained(base)
    cfg = ReasonerTrainConfig(base_model=str(base), lora=True, max_steps=3, **TINY)
    card = train_on_rows(rows, tmp_path / "lora", cfg)
    assert card["model"]["trainable_parameters"] < card["model"]["parameters"] / 4
    assert (tmp_path / "lora" / "adapter_model.safetensors").is_file()
    again = load_reasoner(tmp_path / "lora")
    assert again.config.lora
