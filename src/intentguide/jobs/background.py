"""Work that the plan job hands to forked processes while it goes on: the figures.

Rendering the two figures (matplotlib's import, the trajectory figure, the safety figure)
was about 40 % of a `plan` run's CPU time after the decision, in series with the
verification and the safety report, which do not need them (docs/BENCHMARKS.md, "plan
wall time"). `Background` runs them in one worker process forked from the caller (it shares
the loaded modules and costs a few milliseconds), so the second core draws while the
first verifies. The functions return bytes; every file is still written by the caller,
in its order and atomically.

Two lanes. `warm(fn)` runs fn (the figures' import and first render) in the worker, which
then forks a second process in that warm state (lane 2, `submit_beside`): the safety
figure is drawn there beside the trajectory figure, instead of after it in the one worker
(the trajectory figure takes about 0.6 s, the caller's truth drifts and safety report
about 0.45 s: the safety figure, submitted last, waited for the other). Lane 2 talks to
the caller over a pipe made before the worker is forked; each call's answer is read in its
order.

Where "fork" is not a start method (Windows, or INTENTGUIDE_INLINE_FIGURES=1 in the
environment) the work runs inline at `submit`, with the same result. A worker that dies
(`BrokenProcessPool`, or lane 2's pipe closing without an answer) is not an error of the
run: the work is redone inline. Without lane 2 (no warm-up, or it failed) `submit_beside`
is `submit`.
"""

from __future__ import annotations

import multiprocessing
import os
import pickle
import signal
from collections.abc import Callable
from concurrent.futures import Future, ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from multiprocessing.connection import Connection
from typing import Any

INLINE_ENV = "INTENTGUIDE_INLINE_FIGURES"

_LANE_ENDS: tuple[Connection, Connection] | None = None
"""(the caller's end, lane 2's end) of lane 2's pipe, set in the caller just before the
worker is forked: the worker inherits both, closes the caller's, and hands lane 2's to
lane 2, keeping no copy (so that either side's death closes the pipe for the other)."""


def _serve(conn: Connection) -> None:
    """Lane 2: answer (True, fn(*args)) or (False, the exception) for each (fn, args) until
    None or the caller's end closes."""
    while True:
        try:
            job = conn.recv()
        except (EOFError, OSError):
            return
        if job is None:
            return
        fn, args = job
        try:
            answer: tuple[bool, Any] = (True, fn(*args))
        except Exception as e:  # the caller raises it
            answer = (False, e)
        try:
            conn.send(answer)
        except (pickle.PicklingError, TypeError, AttributeError) as e:  # does not pickle
            conn.send((False, RuntimeError(f"lane 2: {e}")))


def _warm_and_fork(fn: Callable[[], Any]) -> tuple[Any, int | None]:
    """In the worker: fn(), then fork lane 2 from this warm state; (fn's value, lane 2's
    pid or None)."""
    value = fn()
    if _LANE_ENDS is None:
        return value, None
    caller, conn = _LANE_ENDS
    caller.close()
    pid = os.fork()
    if pid == 0:  # lane 2
        try:
            signal.signal(signal.SIGINT, signal.SIG_IGN)  # the caller handles ^C
            _serve(conn)
        finally:
            os._exit(0)
    conn.close()  # lane 2 holds the only copy: its death closes the pipe
    return value, pid


class Task:
    """A submitted call: `result()` is its value (or raises its exception)."""

    def __init__(self, fn: Callable[..., Any], args: tuple[Any, ...],
                 future: Future[Any] | None) -> None:
        self._fn, self._args, self._future = fn, args, future
        self._done = False
        self._value: Any = None
        if future is None:
            self._value, self._done = fn(*args), True

    def result(self) -> Any:
        if not self._done:
            assert self._future is not None
            try:
                self._value = self._future.result()
            except BrokenProcessPool:  # the worker died: redo the work here
                self._value = self._fn(*self._args)
            self._done = True
        return self._value


def forking() -> bool:
    """Whether `Background` uses a forked worker here."""
    return (os.environ.get(INLINE_ENV, "") != "1"
            and "fork" in multiprocessing.get_all_start_methods())


class _LaneTask:
    """A call sent to lane 2: `result()` reads the answers up to its own (in order)."""

    def __init__(self, owner: Background, seq: int, fn: Callable[..., Any],
                 args: tuple[Any, ...]) -> None:
        self._owner, self._seq, self._fn, self._args = owner, seq, fn, args
        self._answer: tuple[bool | None, Any] | None = None

    def result(self) -> Any:
        if self._answer is None:
            self._answer = self._owner._answer(self._seq)
            if self._answer[0] is None:  # lane 2 died without an answer: redo it here
                self._answer = (True, self._fn(*self._args))
        ok, value = self._answer
        if not ok:
            raise value
        return value


class Background:
    """One forked worker process, and a second one forked from it by `warm`, for the
    duration of a `with` block (module docstring). Arguments must be picklable and not
    changed by the caller after `submit`."""

    def __init__(self) -> None:
        self._pool: Any = None
        self._lane: Connection | None = None      # the caller's end of lane 2's pipe
        self._warm: Future[Any] | None = None     # the warm-up, until `_lane_up` reads it
        self._sent = self._received = 0
        self._answers: dict[int, tuple[bool | None, Any]] = {}

    def __enter__(self) -> Background:
        if forking():
            self._pool = ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("fork"))
        return self

    def submit(self, fn: Callable[..., Any], *args: Any) -> Task:
        """fn(*args) in the worker (inline without one); fn must be a module-level
        function."""
        future = None
        if self._pool is not None:
            try:
                future = self._pool.submit(fn, *args)
            except BrokenProcessPool:  # no worker: the work runs inline
                future = None
        return Task(fn, args, future)

    def warm(self, fn: Callable[[], Any]) -> None:
        """fn() in the worker (its value is not kept), which then forks lane 2 in that
        state; call it first, before any `submit`. Inline: nothing to warm."""
        if self._pool is None:
            return
        global _LANE_ENDS
        mine, theirs = multiprocessing.Pipe()
        _LANE_ENDS = (mine, theirs)
        try:
            self._warm = self._pool.submit(_warm_and_fork, fn)  # forks the worker now
        except BrokenProcessPool:
            mine.close()
            return
        finally:
            _LANE_ENDS = None
            theirs.close()
        self._lane = mine

    def submit_beside(self, fn: Callable[..., Any], *args: Any) -> Task | _LaneTask:
        """fn(*args) in lane 2 (`warm`), beside what the worker is doing; `submit` without
        lane 2. Waits for the warm-up to have forked lane 2."""
        if not self._lane_up():
            return self.submit(fn, *args)
        assert self._lane is not None
        try:
            self._lane.send((fn, args))
        except OSError:  # lane 2 is gone: the worker's lane
            self._close_lane()
            return self.submit(fn, *args)
        self._sent += 1
        return _LaneTask(self, self._sent - 1, fn, args)

    def _lane_up(self) -> bool:
        """Whether lane 2 is there; the first call waits for the warm-up to have forked it.
        A broken worker or a failed warm-up: no lane 2 (the call goes to the worker, which
        raises the warm-up's error, or to the inline path)."""
        if self._warm is not None:
            warm, self._warm = self._warm, None
            if warm.exception() is not None or warm.result()[1] is None:
                self._close_lane()
        return self._lane is not None

    def _answer(self, seq: int) -> tuple[bool | None, Any]:
        """Lane 2's answer to call `seq`: (True, value), (False, exception), or (None, None)
        where it died first."""
        while seq not in self._answers:
            try:
                if self._lane is None:
                    raise EOFError
                self._answers[self._received] = self._lane.recv()
                self._received += 1
            except (EOFError, OSError):  # lane 2 is gone: no answer will come
                for k in range(self._received, self._sent):
                    self._answers.setdefault(k, (None, None))
                self._received = self._sent
                self._close_lane()
        return self._answers.pop(seq)

    def _close_lane(self) -> None:
        if self._lane is not None:
            try:
                self._lane.send(None)
            except OSError:
                pass
            self._lane.close()
            self._lane = None

    def __exit__(self, *exc: Any) -> None:
        self._close_lane()
        if self._pool is not None:
            # on an error the caller does not wait for work it will not use (a warm-up)
            self._pool.shutdown(wait=exc[0] is None, cancel_futures=True)
            self._pool = None
