"""jobs.background: the forked figure worker gives the inline result, propagates a
failure, survives a dead worker, and can be switched off."""

from __future__ import annotations

import os

import pytest

from intentguide.jobs import background
from intentguide.jobs.background import INLINE_ENV, Background

PARENT = os.getpid()


def _where(x: int) -> tuple[int, int]:
    return x * 2, os.getpid()


def _fail(x: int) -> int:
    raise ValueError(f"bad {x}")


def _die_in_child(x: int) -> int:
    if os.getpid() != PARENT:
        os._exit(7)  # the worker dies without an answer
    return x + 1


@pytest.mark.skipif(not background.forking(), reason="no fork start method here")
def test_forked_result_and_process():
    with Background() as bg:
        t = bg.submit(_where, 21)
        value, pid = t.result()
    assert value == 42 and pid != os.getpid()


def test_inline_when_switched_off(monkeypatch):
    monkeypatch.setenv(INLINE_ENV, "1")
    assert not background.forking()
    with Background() as bg:
        value, pid = bg.submit(_where, 5).result()
    assert (value, pid) == (10, os.getpid())


def test_failure_propagates():
    with Background() as bg:
        t = bg.submit(_fail, 3)
        with pytest.raises(ValueError, match="bad 3"):
            t.result()


@pytest.mark.skipif(not background.forking(), reason="no fork start method here")
def test_dead_worker_is_redone_inline():
    with Background() as bg:
        assert bg.submit(_die_in_child, 1).result() == 2
        assert bg.submit(_die_in_child, 2).result() == 3  # a broken pool: inline too
