"""Optional annotator: any OpenAI-compatible chat endpoint with the paper's annotation prompt
(paper supplement, "Annotation of reasoning traces from tabularized metrics").

POST {base_url}/chat/completions with the prompt's system message and a user message with
the priority order and a CSV of the converged candidates (only converged ones: "All
candidates are already safe"); the answer must be JSON {"best_candidate_id": int,
"one_line_reason": str}. It is validated: the id is one of the listed candidates, the
reason passes `style.style_problems`. A bad answer (HTTP error, timeout, not JSON, wrong
keys, bad id, style) is retried up to `retries` times, then the rule annotator answers
instead (source "rule-fallback", counted in the examples manifest).

Only the standard library is used (urllib.request). The API key, if the endpoint needs
one, is read from the environment variable named by `api_key_env` (default
OPENAI_API_KEY) and sent as a bearer token; nothing is sent when it is unset.
"""

from __future__ import annotations

import json
import os
import re
import urllib.error
import urllib.request
from collections.abc import Sequence
from typing import Any

import numpy as np

from ...metrics.ranking import converged
from .annotate import Annotation, RuleAnnotator
from .style import style_problems

SYSTEM = (
    "You're an expert spacecraft operator for rendezvous missions.\n"
    "You select one trajectory candidate from metric tables.\n"
    "Follow the priority order (lexicographic), not weighted sum.\n"
    "Output only valid JSON.\n"
    "For one_line_reason, use probabilistic wording to describe why the selected candidate "
    "seems favorable based on its metrics and the intent priority.\n"
    "Avoid absolute superlatives or explicit comparisons, as the candidates may have "
    "tradeoffs and there are no guarantees.\n"
    "Focus on the strengths of the chosen candidate in relation to the mission intent, "
    "without directly stating it is the best or comparing it to others.")
CSV_NAMES: dict[str, str] = {"fuel": "fuel_dv", "time": "time_sec", "observation": "obs",
                             "safety_margin": "safety_margin"}
"""Our metric names -> the column names of the paper's candidate table."""
STYLE_RULES = (
    "Reasoning style constraints:\n"
    "- one_line_reason must be exactly one short sentence.\n"
    "- Do not mention candidate IDs or names.\n"
    "- Avoid comparative/superlative words: lower, higher, lowest, highest, better, best, "
    "worse, worst, more, less.\n"
    "- Avoid ranking symbols or explicit comparisons: >, <, >=, <=, versus, than.\n"
    "- Prefer probabilistic phrasing like: it seems to lead to low delta-v, is expected to "
    "keep transfer time short, has a high chance of supporting observation.")
DEFAULT_RETRIES = 2
DEFAULT_TIMEOUT_S = 60.0


def _policy(c: dict[str, Any]) -> str:
    return "+".join(c["b_seq"]) + f" tf={int(round(c['tf_s']))}s"


def user_prompt(candidates: Sequence[dict[str, Any]], intent: Sequence[str]) -> str:
    """The annotation prompt's user message; rows are the converged candidates with their
    index in `candidates` as id."""
    rows = []
    for i, c in enumerate(candidates):
        if not converged(c):
            continue
        m = c["metrics"]
        rows.append(f"{i},{_policy(c)},{m['fuel_mps']:.4f},{m['time_s']:.0f},"
                    f"{m['observation']:.3f},{m['safety_margin_m']:.2f}")
    return (f"Priority order: {' > '.join(intent)}\n"
            f"Metrics: {', '.join(CSV_NAMES[m] for m in intent)}\n"
            "Rules:\n"
            "- Lower is better for fuel_dv and time_sec.\n"
            "- Higher is better for obs and safety_margin.\n"
            "- All candidates are already safe; safety_margin is a metric of conservatism.\n\n"
            "Candidates CSV:\nid,policy,fuel_dv,time_sec,obs,safety_margin\n"
            + "\n".join(rows) + "\n\n"
            'Return JSON with keys: {"best_candidate_id": <int>, "one_line_reason": '
            '"<short sentence>"}\n\n' + STYLE_RULES)


_FENCE = re.compile(r"^\s*```(?:json)?\s*(.*?)\s*```\s*$", re.DOTALL)


def parse_reply(content: str, candidates: Sequence[dict[str, Any]]) -> tuple[int, str]:
    """(id, reason) of a model reply, or ValueError saying what is wrong with it."""
    m = _FENCE.match(content)
    text = m.group(1) if m else content.strip()
    obj = json.loads(text)  # ValueError on bad JSON
    if not isinstance(obj, dict) or not {"best_candidate_id", "one_line_reason"} <= set(obj):
        raise ValueError("expected keys best_candidate_id and one_line_reason")
    cid, reason = obj["best_candidate_id"], obj["one_line_reason"]
    if isinstance(cid, str) and cid.strip().isdigit():
        cid = int(cid)
    if isinstance(cid, bool) or not isinstance(cid, int):
        raise ValueError(f"best_candidate_id {cid!r} is not an integer")
    if not 0 <= cid < len(candidates) or not converged(candidates[cid]):
        raise ValueError(f"best_candidate_id {cid} is not a listed (converged) candidate")
    if not isinstance(reason, str):
        raise ValueError("one_line_reason is not a string")
    reason = " ".join(reason.replace("\u2019", "'").split())
    problems = style_problems(reason)
    if problems:
        raise ValueError(f"one_line_reason {'; '.join(problems)}")
    return cid, reason


class OpenAIAnnotator:
    """Annotator backed by an OpenAI-compatible endpoint (module docstring)."""

    name = "openai"

    def __init__(self, base_url: str, model: str, *, retries: int = DEFAULT_RETRIES,
                 timeout_s: float = DEFAULT_TIMEOUT_S, temperature: float = 0.0,
                 api_key_env: str = "OPENAI_API_KEY",
                 fallback: RuleAnnotator | None = None) -> None:
        self.url = base_url.rstrip("/") + "/chat/completions"
        self.model = model
        self.retries = retries
        self.timeout_s = timeout_s
        self.temperature = temperature
        self.api_key_env = api_key_env
        self.fallback = fallback or RuleAnnotator()
        self.errors: list[str] = []

    def _post(self, body: dict[str, Any]) -> str:
        headers = {"Content-Type": "application/json"}
        key = os.environ.get(self.api_key_env)
        if key:
            headers["Authorization"] = f"Bearer {key}"
        req = urllib.request.Request(self.url, data=json.dumps(body).encode(), headers=headers,
                                     method="POST")
        with urllib.request.urlopen(req, timeout=self.timeout_s) as resp:  # noqa: S310
            reply = json.loads(resp.read().decode())
        return str(reply["choices"][0]["message"]["content"])

    def annotate(self, candidates: Sequence[dict[str, Any]], intent: Sequence[str],
                 rng: np.random.Generator) -> Annotation:
        if not any(converged(c) for c in candidates):
            return self.fallback.annotate(candidates, intent, rng)  # dropped anyway
        body = {"model": self.model, "temperature": self.temperature,
                "messages": [{"role": "system", "content": SYSTEM},
                             {"role": "user", "content": user_prompt(candidates, intent)}]}
        for attempt in range(1, self.retries + 2):
            try:
                cid, reason = parse_reply(self._post(body), candidates)
            except (OSError, urllib.error.URLError, ValueError, KeyError, IndexError,
                    TypeError) as exc:
                self.errors.append(f"{type(exc).__name__}: {exc}"[:200])
                continue
            return Annotation(cid, reason, "openai", attempt)
        fb = self.fallback.annotate(candidates, intent, rng)
        return Annotation(fb.choice, fb.reason, "rule-fallback", self.retries + 1)
