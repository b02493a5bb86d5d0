"""Prompt and answer text of the reasoning model (paper supplement, "LLM prompts":
"Generation of behavior sequence with reasoning" and "Structured output").

The user message is the paper's, with two documented additions: a line
`mission = <mission>` when the scenario states one, because the admissible sequences
depend on it (docs/CONCEPTS.md, "Missions"); and, in prompt layout 2 (PROMPT_VERSION, the
shipped model's), a line `chief_u0_deg = <deg>`: the chief's mean argument of latitude
u0 = omega + M at t0, rounded to 1 deg, because where the ROE place the chaser on its
relative orbit in RTN, hence every node's range, observation and margin, depends on it
(measured, `benchmarks/label_phase.py`: with only the chief's mean anomaly shifted, the
grid-best answer of an observation-first intent changed in 87 % of the cases, of a
safety-first one in 77 %; docs/RESULTS.md).
Layout 1 (the paper's lines only) stays readable for models trained on it; a model
records its layout in its card (`model.prompt_version`). x0 is written rounded to 0.1 m.

The answer is exactly

    <|think|>\n{reason}\n<|answer|>\n{json}\n<|end|>

with json = {"reasoning": reason, "tf": int seconds, "b_seq": [...]} in compact separators
(as printed in the paper). Rendering through a tokenizer's chat template is done by
`chat_prompt` / `training_text`; a from-scratch tokenizer carries `QWEN_CHAT_TEMPLATE`.
"""

from __future__ import annotations

import json
import re
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from ...errors import InputError
from ...vocab import BEHAVIORS, METRICS, MISSIONS

THINK, ANSWER, END = "<|think|>", "<|answer|>", "<|end|>"
IM_START, IM_END, PAD = "<|im_start|>", "<|im_end|>", "<|pad|>"
SPECIAL_TOKENS: tuple[str, ...] = (PAD, IM_START, IM_END, THINK, ANSWER, END)

SYSTEM_PROMPT = (
    "You are an assistant that selects trajectory-level decisions from structured mission "
    "context.\nFollow intent priority and constraints, reason briefly, and return a strict "
    "JSON answer.")
USER_HEAD = (
    "You're an expert spacecraft operator for rendezvous missions.\n"
    "Task: choose (b_seq, tf) based on mission context and intent priority.\n"
    "Then provide one-line reasoning and justification.")
USER_TAIL = "Return JSON with keys: reasoning, tf, b_seq."
INTENT_SEP = " > "
PROMPT_VERSION = 2
"""The prompt layout new datasets are rendered in (module docstring)."""
PROMPT_VERSIONS = (1, 2)

QWEN_CHAT_TEMPLATE = (
    "{%- for message in messages %}"
    "{{ '<|im_start|>' + message['role'] + '\\n' + message['content'] + '<|im_end|>' + '\\n' }}"
    "{%- endfor %}"
    "{%- if add_generation_prompt %}{{ '<|im_start|>assistant\\n' }}{%- endif %}")
"""Qwen2.5's chat layout (<|im_start|>role\\n...<|im_end|>\\n), without its default system
message: the prompt always has one."""

ANSWER_PREFIX = f"{THINK}\n"


@dataclass(frozen=True)
class PromptInputs:
    """What the prompt states: x0 [m] (rounded to 0.1), r_koz [m], beta, the chief's mean
    argument of latitude [deg] (layout 2; None in layout 1), mission, intent."""

    x0_roe_m: tuple[float, ...]
    r_koz_m: float
    beta: float
    mission: str | None
    intent: tuple[str, ...]
    u0_deg: float | None = None


def _num(v: float) -> str:
    return f"{v:g}"


def format_x0(x0_roe_m: Sequence[float]) -> str:
    """'[0.0, 180.3, ...]': each component rounded to 0.1 m (no negative zero)."""
    return "[" + ", ".join(f"{round(float(v), 1) + 0.0:.1f}" for v in x0_roe_m) + "]"


def chief_u0_deg(chief: Any) -> float:
    """The chief's mean argument of latitude omega + M at t0 [deg], in [0, 360)."""
    return float((float(chief.argp_deg) + float(chief.mean_anomaly_deg)) % 360.0)


def format_u0(u0_deg: float) -> str:
    """Whole degrees in [0, 360) ('360' wraps to '0')."""
    return str(int(round(float(u0_deg))) % 360)


def user_message(x0_roe_m: Sequence[float], r_koz_m: float, beta: float,
                 mission: str | None, intent: Sequence[str], u0_deg: float | None = None
                 ) -> str:
    """The user message; `u0_deg` given: layout 2 (its `chief_u0_deg` line), else 1."""
    lines = [f"x0_roe_m = {format_x0(x0_roe_m)}", f"r_koz = {_num(r_koz_m)}",
             f"beta = {_num(beta)}"]
    if u0_deg is not None:
        lines.append(f"chief_u0_deg = {format_u0(u0_deg)}")
    if mission is not None:
        lines.append(f"mission = {mission}")
    lines.append(f"intent_priority = {INTENT_SEP.join(intent)}")
    return f"{USER_HEAD}\n\n" + "\n".join(lines) + f"\n\n{USER_TAIL}"


def scenario_user_message(scenario: Any, intent: Sequence[str],
                          version: int = PROMPT_VERSION) -> str:
    """The user message of a scenario in prompt layout `version` (1 or 2)."""
    if version not in PROMPT_VERSIONS:
        raise InputError("prompt_version", f"expected one of {PROMPT_VERSIONS}, got {version!r}")
    return user_message(scenario.x0_roe_m, scenario.r_koz_m, scenario.beta, scenario.mission,
                        list(intent), chief_u0_deg(scenario.chief) if version >= 2 else None)


def prompt_version_of(user: str) -> int:
    """The layout a user message was rendered in (2 when it states the chief's u0)."""
    return 2 if _LINE["chief_u0_deg"].search(user) else 1


def messages(user: str) -> list[dict[str, str]]:
    return [{"role": "system", "content": SYSTEM_PROMPT}, {"role": "user", "content": user}]


_LINE = {k: re.compile(rf"^{k} = (.+)$", re.MULTILINE)
         for k in ("x0_roe_m", "r_koz", "beta", "chief_u0_deg", "mission", "intent_priority")}


def parse_user_message(text: str) -> PromptInputs:
    """Inverse of `user_message` (InputError `prompt.<line>` for a missing or bad line)."""
    got: dict[str, str] = {}
    for k, rx in _LINE.items():
        m = rx.search(text)
        if m is None and k not in ("mission", "chief_u0_deg"):
            raise InputError(f"prompt.{k}", "line is missing")
        if m is not None:
            got[k] = m.group(1).strip()
    try:
        x0 = tuple(float(v) for v in json.loads(got["x0_roe_m"]))
        r_koz, beta = float(got["r_koz"]), float(got["beta"])
        u0 = float(got["chief_u0_deg"]) if "chief_u0_deg" in got else None
    except (ValueError, TypeError) as exc:
        raise InputError("prompt", f"has a malformed number ({exc})") from None
    if len(x0) != 6:
        raise InputError("prompt.x0_roe_m", f"expected 6 numbers, got {len(x0)}")
    mission = got.get("mission")
    if mission is not None and mission not in MISSIONS:
        raise InputError("prompt.mission", f"unknown mission {mission!r}")
    intent = tuple(m.strip() for m in got["intent_priority"].split(INTENT_SEP.strip()))
    if sorted(intent) != sorted(METRICS):
        raise InputError("prompt.intent_priority", f"expected a permutation of "
                         f"{', '.join(METRICS)}, got {got['intent_priority']!r}")
    if u0 is not None and not 0.0 <= u0 < 360.0:
        raise InputError("prompt.chief_u0_deg", f"expected degrees in [0, 360), got {u0:g}")
    return PromptInputs(x0, r_koz, beta, mission, intent, u0)


# --- answer --------------------------------------------------------------------------
def answer_json(reason: str, tf_s: float, b_seq: Sequence[str]) -> str:
    """{"reasoning":...,"tf":...,"b_seq":[...]} with tf in whole seconds."""
    return json.dumps({"reasoning": reason, "tf": int(round(tf_s)), "b_seq": list(b_seq)},
                      separators=(",", ":"), ensure_ascii=False)


def tail_string(tf_s: float, b_seq: Sequence[str]) -> str:
    """The part of the answer after '"tf":' up to the end of the JSON line: the
    decision, which the constrained decoder picks from a finite set."""
    return (f"{int(round(tf_s))},\"b_seq\":"
            + json.dumps(list(b_seq), separators=(",", ":")) + "}\n")


def answer_text(reason: str, tf_s: float, b_seq: Sequence[str]) -> str:
    return f"{THINK}\n{reason}\n{ANSWER}\n{answer_json(reason, tf_s, b_seq)}\n{END}"


def json_head(reason: str) -> str:
    """The forced part of the answer between the reason and the decision."""
    return f"\n{ANSWER}\n" + '{"reasoning":' + json.dumps(reason, ensure_ascii=False) + ',"tf":'


@dataclass(frozen=True)
class ParsedAnswer:
    reason: str
    tf_s: float
    b_seq: tuple[str, ...]


_ANSWER_RE = re.compile(re.escape(THINK) + r"\n(.*?)\n" + re.escape(ANSWER) + r"\n(.*?)\n"
                        + re.escape(END), re.DOTALL)


def parse_answer(text: str, same_reason: bool = True) -> ParsedAnswer:
    """Inverse of `answer_text`; InputError `answer` for text that is not well-formed
    (markers, JSON, keys and types; behaviour names known; with same_reason, the JSON's
    reasoning equal to the think text). Admissibility is not checked here."""
    m = _ANSWER_RE.search(text)
    if m is None:
        raise InputError("answer", f"expected {THINK}\\n...\\n{ANSWER}\\n{{json}}\\n{END}")
    think, body = m.group(1), m.group(2)
    try:
        obj: Any = json.loads(body)
    except ValueError as exc:
        raise InputError("answer.json", f"is not valid JSON ({exc})") from None
    if not isinstance(obj, dict) or set(obj) != {"reasoning", "tf", "b_seq"}:
        raise InputError("answer.json", "expected exactly the keys reasoning, tf, b_seq")
    tf, seq, reason = obj["tf"], obj["b_seq"], obj["reasoning"]
    if isinstance(tf, bool) or not isinstance(tf, (int, float)) or not tf > 0:
        raise InputError("answer.json.tf", f"expected a positive number, got {tf!r}")
    if not isinstance(seq, list) or not seq or not all(b in BEHAVIORS for b in seq):
        raise InputError("answer.json.b_seq", f"expected a list of behaviour names, got "
                         f"{seq!r}")
    if same_reason and reason != think:
        raise InputError("answer.json.reasoning", "differs from the think text")
    return ParsedAnswer(think, float(tf), tuple(seq))
