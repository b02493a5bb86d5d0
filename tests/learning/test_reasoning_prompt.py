"""Prompt and answer rendering round-trips, through a from-scratch tokenizer's chat template."""

from __future__ import annotations

import itertools
import json

import numpy as np
import pytest

from intentguide.errors import InputError
from intentguide.learning.reasoning.annotate import rule_reason
from intentguide.learning.reasoning.prompt import (
    ANSWER,
    END,
    SPECIAL_TOKENS,
    SYSTEM_PROMPT,
    THINK,
    answer_text,
    chief_u0_deg,
    format_u0,
    messages,
    parse_answer,
    parse_user_message,
    prompt_version_of,
    scenario_user_message,
    user_message,
)
from intentguide.learning.reasoning.train import decision_spans, encode_example, prompt_text
from intentguide.scenario.sampling import sample_scenario
from intentguide.vocab import METRICS, MISSIONS


@pytest.mark.parametrize("i", range(6))
def test_user_message_round_trip(i):
    sc = sample_scenario(4, i)
    intent = list(list(itertools.permutations(METRICS))[(5 * i) % 24])
    for mission in (sc.mission, None):
        text = user_message(sc.x0_roe_m, sc.r_koz_m, sc.beta, mission, intent)
        back = parse_user_message(text)
        assert np.allclose(back.x0_roe_m, sc.x0_roe_m, atol=0.05 + 1e-9)
        assert back.r_koz_m == sc.r_koz_m and back.beta == sc.beta
        assert back.mission == mission and list(back.intent) == intent
        assert ("mission = " in text) == (mission is not None)
        assert f"intent_priority = {' > '.join(intent)}" in text
        assert text.startswith("You're an expert spacecraft operator for rendezvous missions.")
        assert text.endswith("Return JSON with keys: reasoning, tf, b_seq.")


def test_layout_2_states_the_chiefs_argument_of_latitude():
    sc = sample_scenario(4, 1)
    intent = list(METRICS)
    u0 = (sc.chief.argp_deg + sc.chief.mean_anomaly_deg) % 360
    text = scenario_user_message(sc, intent)
    assert f"\nbeta = {sc.beta:g}\nchief_u0_deg = {round(u0) % 360}\n" in text
    assert prompt_version_of(text) == 2 and parse_user_message(text).u0_deg == round(u0) % 360
    one = scenario_user_message(sc, intent, 1)
    assert prompt_version_of(one) == 1 and parse_user_message(one).u0_deg is None
    assert one == user_message(sc.x0_roe_m, sc.r_koz_m, sc.beta, sc.mission, intent)
    assert text.replace(f"chief_u0_deg = {round(u0) % 360}\n", "") == one
    with pytest.raises(InputError, match="prompt_version"):
        scenario_user_message(sc, intent, 3)
    with pytest.raises(InputError, match="prompt.chief_u0_deg"):
        parse_user_message(text.replace(f"chief_u0_deg = {round(u0) % 360}", "chief_u0_deg = 400"))
    chief = sc.chief.model_copy(update={"argp_deg": 300.0, "mean_anomaly_deg": 59.7})
    assert chief_u0_deg(chief) == pytest.approx(359.7) and format_u0(359.7) == "0"


def test_user_message_format_is_the_papers():
    text = user_message([0.04, 180.26, -0.01, 50.0, 0.0, -49.96], 30.0, 1.25, "flyby",
                        ["fuel", "time", "observation", "safety_margin"])
    assert "x0_roe_m = [0.0, 180.3, 0.0, 50.0, 0.0, -50.0]" in text
    assert "\nr_koz = 30\nbeta = 1.25\nmission = flyby\n" in text
    assert MISSIONS  # the mission line names one of the known missions
    with pytest.raises(InputError, match="prompt.intent_priority"):
        parse_user_message(text.replace("fuel > time", "fuel > fuel"))
    with pytest.raises(InputError, match="prompt.x0_roe_m"):
        parse_user_message(text.replace("x0_roe_m = ", "x0 = "))


def test_answer_round_trip_and_format():
    reason, _ = rule_reason(["time", "fuel", "observation", "safety_margin"],
                            np.random.default_rng(3))
    text = answer_text(reason, 36000.0, ["approach_from_plus_vbar", "station_keeping"])
    assert text.startswith(f"{THINK}\n{reason}\n{ANSWER}\n{{")
    assert text.endswith(f"}}\n{END}")
    body = text.split("\n")[3]
    assert body == json.dumps({"reasoning": reason, "tf": 36000,
                               "b_seq": ["approach_from_plus_vbar", "station_keeping"]},
                              separators=(",", ":"))
    p = parse_answer(text)
    assert p.reason == reason and p.tf_s == 36000.0
    assert p.b_seq == ("approach_from_plus_vbar", "station_keeping")
    a, b = decision_spans(text)
    assert text[a[0]:a[1]] == "36000"
    assert text[b[0]:b[1]] == '["approach_from_plus_vbar","station_keeping"]'


@pytest.mark.parametrize("bad, field", [
    ("no markers at all", "answer"),
    (f"{THINK}\nr\n{ANSWER}\n{{not json}}\n{END}", "answer.json"),
    (f'{THINK}\nr\n{ANSWER}\n{{"reasoning":"r","tf":900}}\n{END}', "answer.json"),
    (f'{THINK}\nr\n{ANSWER}\n{{"reasoning":"r","tf":-9,"b_seq":["expand_rn"]}}\n{END}',
     "answer.json.tf"),
    (f'{THINK}\nr\n{ANSWER}\n{{"reasoning":"r","tf":900,"b_seq":["warp"]}}\n{END}',
     "answer.json.b_seq"),
    (f'{THINK}\nr\n{ANSWER}\n{{"reasoning":"s","tf":900,"b_seq":["expand_rn"]}}\n{END}',
     "answer.json.reasoning"),
])
def test_parse_answer_rejects_malformed_text(bad, field):
    with pytest.raises(InputError) as exc:
        parse_answer(bad)
    assert exc.value.field == field


@pytest.fixture(scope="module")
def tokenizer():
    pytest.importorskip("transformers")
    from intentguide.learning.reasoning.tokenizer import train_tokenizer

    texts = []
    for i in range(8):
        sc = sample_scenario(1, i)
        reason, _ = rule_reason(sc.intent, np.random.default_rng(i))
        texts += [SYSTEM_PROMPT, user_message(sc.x0_roe_m, sc.r_koz_m, sc.beta, sc.mission,
                                              sc.intent),
                  answer_text(reason, 27000.0, ["drift_minus_v", "shrink_rn"])]
    return train_tokenizer(texts, 400)


def test_chat_template_renders_like_qwen(tokenizer):
    user = user_message([0.0, 180.0, 0.0, 50.0, 0.0, 50.0], 30.0, 1.0, None, list(METRICS))
    text = tokenizer.apply_chat_template(messages(user), tokenize=False,
                                         add_generation_prompt=True)
    assert text == (f"<|im_start|>system\n{SYSTEM_PROMPT}<|im_end|>\n"
                    f"<|im_start|>user\n{user}<|im_end|>\n<|im_start|>assistant\n")
    assert prompt_text(tokenizer, SYSTEM_PROMPT, user) == text
    ids = tokenizer.encode(text, add_special_tokens=False)
    assert tokenizer.decode(ids) == text
    for t in SPECIAL_TOKENS:
        assert len(tokenizer.encode(t, add_special_tokens=False)) == 1
    assert tokenizer.eos_token == "<|im_end|>" and tokenizer.pad_token == "<|pad|>"


def test_encoded_example_masks_the_prompt_and_weights_the_decision(tokenizer):
    user = user_message([0.0, 180.0, 0.0, 50.0, 0.0, 50.0], 30.0, 1.0, "flyby",
                        list(METRICS))
    reason = "This plan seems to save fuel."
    ans = answer_text(reason, 45000.0, ["drift_minus_v", "shrink_rn"])
    enc = encode_example(tokenizer, SYSTEM_PROMPT, user, ans, 2.0, 1.0)
    head = prompt_text(tokenizer, SYSTEM_PROMPT, user)
    n_head = len(tokenizer.encode(head, add_special_tokens=False))
    assert all(w == 0.0 for w in enc.weights[:n_head])
    assert all(w > 0.0 for w in enc.weights[n_head:])
    dec_text = tokenizer.decode([i for i, d in zip(enc.ids, enc.decision, strict=True) if d])
    assert "45000" in dec_text and "drift_minus_v" in dec_text and "shrink_rn" in dec_text
    assert reason not in dec_text
    assert all(w == 2.0 for w, d in zip(enc.weights, enc.decision, strict=True) if d)
    assert tokenizer.decode(enc.ids) == head + ans + "<|im_end|>"


@pytest.mark.parametrize("gen", [False, True])
def test_chatml_without_jinja2_renders_what_jinja2_renders(gen):
    """The lean tokenizer renders the shipped template (ChatML, `QWEN_CHAT_TEMPLATE`)
    without jinja2: the same text as jinja2 with transformers' settings, contents with
    braces, template syntax, newlines, unicode and nothing at all included."""
    import jinja2

    from intentguide.learning.reasoning.lean import render_chatml
    from intentguide.learning.reasoning.prompt import QWEN_CHAT_TEMPLATE

    tmpl = jinja2.Environment(trim_blocks=True, lstrip_blocks=True).from_string(
        QWEN_CHAT_TEMPLATE)
    convos = [[], [{"role": "system", "content": SYSTEM_PROMPT}],
              [{"role": "system", "content": "{{ x }} {% if %} \n\n  δλ = 180°"},
               {"role": "user", "content": ""},
               {"role": "assistant", "content": "<|im_end|> done\n"}]]
    for msgs in convos:
        assert render_chatml(msgs, gen) == tmpl.render(messages=msgs,
                                                       add_generation_prompt=gen)


def test_the_lean_tokenizer_keeps_jinja2_for_another_template(tmp_path):
    import shutil

    from intentguide.learning.reasoning.lean import CHAT_TEMPLATE_FILE, LeanTokenizer
    from intentguide.learning.reasoning.model import model_directory

    src = model_directory(None)
    for name in ("tokenizer.json", "tokenizer_config.json"):
        shutil.copy(src / name, tmp_path / name)
    (tmp_path / CHAT_TEMPLATE_FILE).write_text(
        "{% for m in messages %}[{{ m['role'] }}] {{ m['content'] }}\n{% endfor %}")
    msgs = [{"role": "user", "content": "fuel first"}]
    assert LeanTokenizer(tmp_path).apply_chat_template(msgs) == "[user] fuel first\n"
    shipped = LeanTokenizer(src)
    assert shipped._template is None  # ChatML: rendered without jinja2
    assert shipped.apply_chat_template(msgs, add_generation_prompt=True) == (
        "<|im_start|>user\nfuel first<|im_end|>\n<|im_start|>assistant\n")
