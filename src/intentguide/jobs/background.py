"""Work that the plan job hands to one forked process while it goes on: the figures.

Rendering the two figures (matplotlib's import, the trajectory figure, the safety figure)
was about 40 % of a `plan` run's CPU time after the decision, in series with the
verification and the safety report, which do not need them (docs/BENCHMARKS.md, "plan
wall time"). `Background` runs them in one worker process forked from the caller (it shares
the loaded modules and costs a few milliseconds), so the second core draws while the
first verifies. The functions return bytes; every file is still written by the caller,
in its order and atomically.

Where "fork" is not a start method (Windows, or INTENTGUIDE_INLINE_FIGURES=1 in the
environment) the work runs inline at `submit`, with the same result. A worker that dies
(`BrokenProcessPool`) is not an error of the run: the work is redone inline.
"""

from __future__ import annotations

import multiprocessing
import os
from collections.abc import Callable
from concurrent.futures import Future, ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from typing import Any

INLINE_ENV = "INTENTGUIDE_INLINE_FIGURES"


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


class Background:
    """One forked worker process for the duration of a `with` block (module docstring).
    Arguments must be picklable and not changed by the caller after `submit`."""

    def __init__(self) -> None:
        self._pool: Any = None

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

    def __exit__(self, *exc: Any) -> None:
        if self._pool is not None:
            # on an error the caller does not wait for work it will not use (a warm-up)
            self._pool.shutdown(wait=exc[0] is None, cancel_futures=True)
            self._pool = None
