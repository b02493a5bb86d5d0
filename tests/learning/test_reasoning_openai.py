"""The OpenAI-compatible annotator against a local HTTP server started by the test:
a good answer is used; bad JSON, bad ids and style violations are retried, then the rule
annotator answers."""

from __future__ import annotations

import json
import threading
from collections.abc import Iterator
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

import numpy as np
import pytest

from intentguide.learning.reasoning.openai_annotator import (
    OpenAIAnnotator,
    parse_reply,
    user_prompt,
)
from intentguide.vocab import METRICS


def cand(fuel, time, obs, safety, status="converged"):
    return {"b_seq": ["drift_minus_v", "shrink_rn"], "tf_s": time, "status": status,
            "metrics": {"fuel_mps": fuel, "time_s": time, "observation": obs,
                        "observation_steps": 3, "safety_margin_m": safety}}


TABLE = [cand(0.01, 54000, -80.0, 5.0), cand(0.20, 18000, -70.0, 8.0),
         cand(0.15, 45000, -10.0, 2.0, status="infeasible"), cand(0.18, 63000, -60.0, 40.0)]
INTENT = ["time", "fuel", "observation", "safety_margin"]
GOOD = json.dumps({"best_candidate_id": 1,
                   "one_line_reason": "It seems to keep the transfer time short."})


class _Server:
    """Serves scripted chat-completion replies (bounded: at most len(replies) requests)."""

    def __init__(self, replies: list[str]) -> None:
        self.replies = list(replies)
        self.requests: list[dict] = []
        outer = self

        class Handler(BaseHTTPRequestHandler):
            def do_POST(self) -> None:  # noqa: N802 (http.server API)
                body = json.loads(self.rfile.read(int(self.headers["Content-Length"])))
                outer.requests.append({"path": self.path, "body": body})
                if not outer.replies:
                    self.send_response(500)
                    self.end_headers()
                    return
                content = outer.replies.pop(0)
                data = json.dumps({"choices": [{"message": {"role": "assistant",
                                                            "content": content}}]}).encode()
                self.send_response(200)
                self.send_header("Content-Type", "application/json")
                self.send_header("Content-Length", str(len(data)))
                self.end_headers()
                self.wfile.write(data)

            def log_message(self, *args: object) -> None:
                pass

        self.httpd = ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        self.url = f"http://127.0.0.1:{self.httpd.server_address[1]}/v1"
        self.thread = threading.Thread(target=self.httpd.serve_forever, daemon=True)
        self.thread.start()

    def close(self) -> None:
        self.httpd.shutdown()
        self.httpd.server_close()
        self.thread.join(timeout=5)


@pytest.fixture
def server() -> Iterator:
    made: list[_Server] = []

    def start(replies: list[str]) -> _Server:
        s = _Server(replies)
        made.append(s)
        return s

    yield start
    for s in made:
        s.close()


def test_good_answer_is_used(server):
    s = server([GOOD])
    ann = OpenAIAnnotator(s.url, "test-model", timeout_s=5).annotate(
        TABLE, INTENT, np.random.default_rng(0))
    assert (ann.choice, ann.source, ann.requests) == (1, "openai", 1)
    assert ann.reason == "It seems to keep the transfer time short."
    req = s.requests[0]
    assert req["path"] == "/v1/chat/completions"
    assert req["body"]["model"] == "test-model"
    system, user = req["body"]["messages"]
    assert system["role"] == "system" and "lexicographic" in system["content"]
    assert "Priority order: time > fuel > observation > safety_margin" in user["content"]
    assert "Metrics: time_sec, fuel_dv, obs, safety_margin" in user["content"]
    assert "id,policy,fuel_dv,time_sec,obs,safety_margin" in user["content"]
    assert "\n2," not in user["content"]  # the failed candidate is not listed


def test_bad_json_is_retried_then_falls_back_to_the_rule(server):
    s = server(["not json", "{\"best_candidate_id\": 1}", "```json\n{oops}\n```"])
    ann = OpenAIAnnotator(s.url, "m", retries=2, timeout_s=5).annotate(
        TABLE, INTENT, np.random.default_rng(0))
    assert len(s.requests) == 3
    assert ann.source == "rule-fallback" and ann.requests == 3
    assert ann.choice == 1  # the lexicographic choice: shortest time


def test_a_bad_reply_then_a_good_one(server):
    bad_id = json.dumps({"best_candidate_id": 2, "one_line_reason": "It seems fine."})
    bad_style = json.dumps({"best_candidate_id": 0,
                            "one_line_reason": "It is better than candidate 3."})
    fenced = "```json\n" + json.dumps({"best_candidate_id": "3", "one_line_reason":
                                       "It seems to keep a wide safety margin."}) + "\n```"
    s = server([bad_id, bad_style, fenced])
    a = OpenAIAnnotator(s.url, "m", retries=2, timeout_s=5)
    ann = a.annotate(TABLE, INTENT, np.random.default_rng(0))
    assert (ann.choice, ann.source, ann.requests) == (3, "openai", 3)
    assert len(a.errors) == 2 and "not a listed" in a.errors[0]


def test_unreachable_endpoint_falls_back():
    a = OpenAIAnnotator("http://127.0.0.1:9", "m", retries=1, timeout_s=2)
    ann = a.annotate(TABLE, list(METRICS), np.random.default_rng(0))
    assert ann.source == "rule-fallback" and ann.choice == 0


def test_parse_reply_and_prompt():
    assert parse_reply(GOOD, TABLE) == (1, "It seems to keep the transfer time short.")
    with pytest.raises(ValueError):
        parse_reply(json.dumps({"best_candidate_id": 9, "one_line_reason": "Fine."}), TABLE)
    text = user_prompt(TABLE, INTENT)
    assert text.count("drift_minus_v+shrink_rn tf=") == 3
