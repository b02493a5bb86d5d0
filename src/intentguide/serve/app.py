"""The operator console's ASGI app (Starlette): the page, its static files and the JSON API.

- `/` the page, `/static/*` its HTML/JS/CSS, `/vendor/plotly.min.js` the plotly.js bundled
  with the `plotly` Python package (copied into the server's folder at start; never a CDN).
- `/api/health`, `/api/describe`, `/api/intent` (words -> the intent object; 422 when the
  parser abstains), `/api/plan`, `/api/solve`, `/api/verify`, `/api/safety`, `/api/export`
  (interfaces.md, "Command line"); the work is done by `service`, the library's one bridge;
  `/api/simulate` (the closed loop, `sim.request.simulate_request`) by the `sim` library.
- Only requests to the bound address: a `Host` header other than the bound host and port
  (for a loopback bind: localhost, 127.0.0.1 or [::1] at the port) is a 400 naming `Host`
  (a page on another site that resolves its own name to this address, DNS rebinding, gets
  nothing); a wildcard bind (0.0.0.0, ::) cannot know its names and takes any `Host`.
- Request bodies are JSON only: a POST whose `Content-Type` is not application/json is a
  415 naming `Content-Type` (a page on another site can send text/plain or form bodies
  without asking, never application/json).
- Bad input: 422 `{"field", "error"}` (also a body nested deeper than
  `schemas.MAX_JSON_DEPTH` or repeating a key); an export of a trajectory that is not a valid plan
  without `allow_unverified`: 409 `{"field", "error"}`; a body over `max_body_bytes`: 413
  naming `body`;
  more requests waiting than `max_queued`: 503; any other failure: 500 `{"error", "id"}`,
  logged with its traceback under that id, never sent to the client.
- Plans, solves, verifications and exports run in a process pool of `workers` processes,
  so several tabs are served at once and `health` answers while solves run.
- Nothing is written outside one temporary folder per server, removed at shutdown.
"""

from __future__ import annotations

import asyncio
import ipaddress
import logging
import os
import shutil
import tempfile
import uuid
from collections.abc import AsyncIterator, Callable
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from contextlib import asynccontextmanager
from dataclasses import dataclass
from importlib import resources
from multiprocessing import get_context
from pathlib import Path
from typing import Any

from starlette.applications import Starlette
from starlette.concurrency import run_in_threadpool
from starlette.datastructures import Headers
from starlette.middleware import Middleware
from starlette.requests import Request
from starlette.responses import FileResponse, JSONResponse, Response
from starlette.routing import Mount, Route
from starlette.staticfiles import StaticFiles
from starlette.types import ASGIApp, Receive, Scope, Send

import intentguide.serve.service as service  # the module (tests patch its functions)

from .. import VERSION_STRING
from ..errors import ExportRefused, InputError
from ..intent.resolve import parse_answer
from ..sim.request import simulate_request

log = logging.getLogger("intentguide.serve")

STATIC_DIR = Path(__file__).with_name("static")
MAX_BODY_BYTES = 2 * 1024 * 1024
"""Largest request body [bytes]; a trajectory of N = 100 nodes is about 60 kB."""
QUEUED_PER_WORKER = 16
"""Requests allowed to wait per worker process before the server answers 503."""


JSON_MEDIA_TYPE = "application/json"
LOOPBACK_NAMES = ("localhost", "127.0.0.1", "[::1]")
"""The names of this machine that a loopback bind answers to (as equivalent)."""
WILDCARD_HOSTS = ("0.0.0.0", "::", "")


@dataclass(frozen=True)
class ServeSettings:
    host: str = "127.0.0.1"
    """The bound address (`serve --host`): requests must name it (or, for a loopback bind,
    any of LOOPBACK_NAMES) and `port` in their Host header."""
    port: int = 8765
    workers: int = 2
    max_body_bytes: int = MAX_BODY_BYTES
    preload: bool = True
    """Load the default (neural) stages in each worker at start, so the first plan is fast."""

    @property
    def max_queued(self) -> int:
        return QUEUED_PER_WORKER * self.workers


def allowed_hosts(host: str, port: int) -> frozenset[str] | None:
    """The Host header values the server at (host, port) answers (lowercase, with the
    port; without one for port 80); None for a wildcard bind (any)."""
    if host in WILDCARD_HOSTS:
        return None
    bare = host.lower()
    try:
        ip = ipaddress.ip_address(bare)
    except ValueError:
        ip = None
    if ip is not None and ip.version == 6:
        bare = f"[{ip.compressed}]"
    names = {bare}
    if bare == "localhost" or (ip is not None and ip.is_loopback):
        names |= set(LOOPBACK_NAMES)
    with_port = {f"{n}:{port}" for n in names}
    return frozenset(with_port | (names if port == 80 else set()))


class HostCheck:
    """ASGI middleware: a request whose Host header the server does not answer to
    (`allowed_hosts`) gets 400 `{"field": "Host", "error"}` and reaches no route."""

    def __init__(self, app: ASGIApp, allowed: frozenset[str] | None) -> None:
        self.app = app
        self.allowed = allowed

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if self.allowed is not None and scope["type"] in ("http", "websocket"):
            host = Headers(scope=scope).get("host", "").strip().lower()
            if host not in self.allowed:
                shown = ", ".join(sorted(self.allowed))
                answer = JSONResponse({"field": "Host", "error": f"{host[:80]!r} is not this "
                                       f"server's address (expected one of {shown})"},
                                      status_code=400)
                await answer(scope, receive, send)
                return
        await self.app(scope, receive, send)


class NotJson(Exception):
    """A request body that is not declared as JSON (415)."""


class BodyTooLarge(Exception):
    """A request body over the server's limit (413)."""


class Busy(Exception):
    """Too many requests waiting for a worker (503)."""


def _guarded(fn: Callable[..., Any], *args: Any) -> tuple[str, Any]:
    """Run fn in a worker; an InputError comes back as data (its (field, expected) pair),
    since its constructor signature does not survive pickling as an exception."""
    try:
        return "ok", fn(*args)
    except InputError as err:
        return "input_error", (err.field, err.expected)


CACHE_VARS = ("XDG_CACHE_HOME", "MPLCONFIGDIR", "HF_HOME", "TORCH_HOME")
"""Cache locations of the libraries a worker may load, pointed into the server's folder."""


def _init_worker(cache_dir: str, preload: bool, workers: int = 1) -> None:
    """Worker start: caches inside the server's folder; the decision's solve threads for
    `workers` such processes sharing the cores (`decision.evaluate.solve_threads`: one
    each for two workers on two cores, where two threads each measured 0.99 against 1.06
    plans/s under load); with `preload`, load the stages."""
    from ..decision.evaluate import THREADS_ENV, solve_threads

    for var in CACHE_VARS:
        os.environ[var] = os.path.join(cache_dir, var.lower())
    os.environ.setdefault(THREADS_ENV, str(solve_threads(workers)))
    if preload:
        service.warm_up()


def simulate_in_worker(data: Any) -> Any:
    """`/api/simulate` in a worker: the closed loop of `intentguide simulate` on a posted
    trajectory (`sim.request.simulate_request`; imported there, not at server start)."""

    return simulate_request(data)


def _noop() -> None:
    """A task that only makes the pool start a worker (and run its initializer)."""


def plotly_js_source() -> Path:
    """The plotly.js bundled with the `plotly` Python package."""
    return Path(str(resources.files("plotly") / "package_data" / "plotly.min.js"))


class Console:
    """The app's state: settings, the per-server folder, the process pool, the queue count."""

    def __init__(self, settings: ServeSettings) -> None:
        self.settings = settings
        self.work_dir: Path | None = None
        self.pool: ProcessPoolExecutor | None = None
        self.in_flight = 0
        self._warming: list[Any] = []  # the preload no-ops of the current pool

    def start(self) -> None:
        self.work_dir = Path(tempfile.mkdtemp(prefix="intentguide-serve-"))
        shutil.copyfile(plotly_js_source(), self.work_dir / "plotly.min.js")
        self.pool = self._new_pool()

    def _new_pool(self) -> ProcessPoolExecutor:
        """A pool of spawned workers (no fork of the server's threads), their caches in the
        server's folder; with `preload`, one no-op per worker starts them all now, each
        loading the stages in its initializer."""
        assert self.work_dir is not None
        pool = ProcessPoolExecutor(
            max_workers=self.settings.workers, mp_context=get_context("spawn"),
            initializer=_init_worker,
            initargs=(str(self.work_dir / "cache"), self.settings.preload,
                      self.settings.workers))
        self._warming = ([pool.submit(_noop) for _ in range(self.settings.workers)]
                         if self.settings.preload else [])
        return pool

    @property
    def ready(self) -> bool:
        """Whether the pool answers without start-up delay: the preload no-ops are done (a
        worker that ran one has loaded the stages); always true without preload."""
        return self.pool is not None and all(f.done() for f in self._warming)

    def stop(self) -> None:
        if self.pool is not None:
            self.pool.shutdown(wait=True, cancel_futures=True)
            self.pool = None
        if self.work_dir is not None:
            shutil.rmtree(self.work_dir, ignore_errors=True)
            self.work_dir = None

    async def run(self, fn: Callable[..., Any], *args: Any) -> Any:
        """fn(*args) in the pool; InputError re-raised here; a broken pool is replaced."""
        if self.in_flight >= self.settings.max_queued:
            raise Busy()
        assert self.pool is not None
        self.in_flight += 1
        try:
            kind, value = await asyncio.wrap_future(self.pool.submit(_guarded, fn, *args))
        except BrokenProcessPool:
            self.pool = self._new_pool()
            raise
        finally:
            self.in_flight -= 1
        if kind == "input_error":
            raise InputError(*value)
        return value


async def read_json_body(request: Request, limit: int) -> Any:
    """The request's JSON body: Content-Type application/json (NotJson otherwise), at most
    `limit` bytes (BodyTooLarge otherwise)."""
    media = request.headers.get("content-type", "").split(";")[0].strip().lower()
    if media != JSON_MEDIA_TYPE:
        raise NotJson(media)
    declared = request.headers.get("content-length")
    if declared is not None and declared.isdigit() and int(declared) > limit:
        raise BodyTooLarge()
    chunks, size = [], 0
    async for chunk in request.stream():
        size += len(chunk)
        if size > limit:
            raise BodyTooLarge()
        chunks.append(chunk)
    if size == 0:
        raise InputError("body", "is empty (expected a JSON object)")
    return service.finite_json(b"".join(chunks))


def create_app(settings: ServeSettings | None = None) -> Starlette:
    """The console app; its pool and folder live from startup to shutdown (lifespan)."""
    console = Console(settings or ServeSettings())

    async def body(request: Request) -> Any:
        return await read_json_body(request, console.settings.max_body_bytes)

    async def index(_: Request) -> Response:
        return FileResponse(STATIC_DIR / "index.html", media_type="text/html")

    async def plotly_js(_: Request) -> Response:
        assert console.work_dir is not None
        return FileResponse(console.work_dir / "plotly.min.js",
                            media_type="text/javascript")

    async def no_icon(_: Request) -> Response:
        return Response(status_code=204)

    async def health(_: Request) -> Response:
        return JSONResponse({"status": "ok", "ready": console.ready,
                             "version": VERSION_STRING,
                             "workers": console.settings.workers,
                             "in_flight": console.in_flight})

    async def describe(request: Request) -> Response:
        data = await body(request) if request.method == "POST" else {}
        return JSONResponse(await run_in_threadpool(service.describe, data))

    async def intent(request: Request) -> Response:

        data = await body(request)
        sc = service.scenario_of(data) if isinstance(data, dict) and "scenario" in data \
            else service.scenario_of({"scenario": "default"})
        return JSONResponse(await run_in_threadpool(parse_answer, data, sc))

    async def plan(request: Request) -> Response:
        return JSONResponse(await console.run(service.plan, await body(request)))

    async def solve(request: Request) -> Response:
        return JSONResponse(await console.run(service.solve, await body(request)))

    async def verify(request: Request) -> Response:
        data = await body(request)
        return JSONResponse(await console.run(service.verify, data))

    async def safety(request: Request) -> Response:
        data = await body(request)
        return JSONResponse(await console.run(service.safety, data))

    async def simulate(request: Request) -> Response:
        return JSONResponse(await console.run(simulate_in_worker, await body(request)))

    async def export(request: Request) -> Response:
        data = await body(request)
        blob, media, name = await console.run(service.export, data)
        return Response(blob, media_type=media,
                        headers={"Content-Disposition": f'attachment; filename="{name}"'})

    async def on_input_error(_: Request, exc: Exception) -> Response:
        assert isinstance(exc, InputError)
        return JSONResponse({"field": exc.field, "error": exc.expected}, status_code=422)

    async def on_refused(_: Request, exc: Exception) -> Response:
        assert isinstance(exc, ExportRefused)
        return JSONResponse({"field": exc.field, "error": f"{exc.reason}; nothing exported "
                             "(send \"allow_unverified\": true to export it anyway, marked "
                             "in the file)"}, status_code=409)

    async def on_not_json(_: Request, exc: Exception) -> Response:
        got = str(exc) or "none"
        return JSONResponse({"field": "Content-Type", "error": f"expected {JSON_MEDIA_TYPE} "
                             f"(got {got[:80]!r}): request bodies are JSON"}, status_code=415)

    async def on_too_large(_: Request, exc: Exception) -> Response:
        limit = console.settings.max_body_bytes
        return JSONResponse({"field": "body", "error": f"larger than the limit of {limit} "
                             "bytes"}, status_code=413)

    async def on_busy(_: Request, exc: Exception) -> Response:
        return JSONResponse({"error": f"busy: {console.in_flight} requests waiting; retry "
                             "later"}, status_code=503, headers={"Retry-After": "5"})

    async def on_internal(request: Request, exc: Exception) -> Response:
        err_id = uuid.uuid4().hex[:12]
        log.error("internal error %s on %s %s", err_id, request.method, request.url.path,
                  exc_info=exc)
        return JSONResponse({"error": "internal error", "id": err_id}, status_code=500)

    @asynccontextmanager
    async def lifespan(_: Starlette) -> AsyncIterator[None]:
        console.start()
        log.info("console folder %s, %d worker(s)", console.work_dir, console.settings.workers)
        try:
            yield
        finally:
            console.stop()

    routes = [
        Route("/", index),
        Route("/favicon.ico", no_icon),
        Route("/vendor/plotly.min.js", plotly_js),
        Mount("/static", StaticFiles(directory=STATIC_DIR), name="static"),
        Route("/api/health", health),
        Route("/api/describe", describe, methods=["GET", "POST"]),
        Route("/api/intent", intent, methods=["POST"]),
        Route("/api/plan", plan, methods=["POST"]),
        Route("/api/solve", solve, methods=["POST"]),
        Route("/api/verify", verify, methods=["POST"]),
        Route("/api/safety", safety, methods=["POST"]),
        Route("/api/export", export, methods=["POST"]),
        Route("/api/simulate", simulate, methods=["POST"]),
    ]
    hosts = allowed_hosts(console.settings.host, console.settings.port)
    app = Starlette(routes=routes, lifespan=lifespan,
                    middleware=[Middleware(HostCheck, allowed=hosts)], exception_handlers={
                        InputError: on_input_error, ExportRefused: on_refused,
                        NotJson: on_not_json, BodyTooLarge: on_too_large, Busy: on_busy,
                        Exception: on_internal})
    app.state.console = console
    return app
