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


def _warm() -> int:
    return os.getpid()


def _die_in_lane(x: int) -> int:
    if os.getpid() != PARENT:
        os._exit(9)  # lane 2 dies without an answer
    return x + 1


@pytest.mark.skipif(not background.forking(), reason="no fork start method here")
def test_second_lane_runs_beside_the_worker_and_keeps_the_order():
    """`warm` forks lane 2 from the warm worker: `submit_beside` runs there (neither the
    caller nor the worker), and each answer goes to its own call, whatever the order in
    which they are read."""
    with Background() as bg:
        bg.warm(_warm)
        worker = bg.submit(_where, 1)
        beside = [bg.submit_beside(_where, k) for k in (2, 3, 4)]
        w_value, w_pid = worker.result()
        got = [t.result() for t in reversed(beside)][::-1]
        assert beside[0].result() == got[0]  # an answer read twice is the same
    assert w_value == 2 and w_pid != PARENT
    assert [v for v, _ in got] == [4, 6, 8]
    pids = {p for _, p in got}
    assert len(pids) == 1 and pids.isdisjoint({PARENT, w_pid})


@pytest.mark.skipif(not background.forking(), reason="no fork start method here")
def test_second_lane_failure_propagates_and_a_dead_lane_is_redone_inline():
    with Background() as bg:
        bg.warm(_warm)
        with pytest.raises(ValueError, match="bad 5"):
            bg.submit_beside(_fail, 5).result()
        assert bg.submit_beside(_where, 1).result()[0] == 2  # the lane goes on after it
        first, second = bg.submit_beside(_die_in_lane, 1), bg.submit_beside(_die_in_lane, 2)
        assert (second.result(), first.result()) == (3, 2)  # both redone here
        value, pid = bg.submit_beside(_where, 3).result()  # no lane now: the worker's
    assert value == 6 and pid != PARENT


def test_without_a_warm_up_beside_is_the_worker(monkeypatch):
    with Background() as bg:
        assert bg.submit_beside(_where, 4).result()[0] == 8
    monkeypatch.setenv(INLINE_ENV, "1")
    with Background() as bg:
        bg.warm(_warm)  # inline: nothing to warm
        assert bg.submit_beside(_where, 5).result() == (10, PARENT)


def _boom() -> None:
    raise RuntimeError("no matplotlib")


@pytest.mark.skipif(not background.forking(), reason="no fork start method here")
def test_a_failed_warm_up_leaves_the_work_to_the_worker():
    with Background() as bg:
        bg.warm(_boom)
        value, pid = bg.submit_beside(_where, 2).result()
    assert value == 4 and pid != PARENT
