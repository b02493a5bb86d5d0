"""Verb `serve`: the operator console (page + JSON API under /api/) on a local port."""

from __future__ import annotations

import ipaddress
import socket

import typer

from ..errors import InputError
from ..limits import MAX_WORKERS
from .common import check_size, command, console

LOCAL_NAMES = ("localhost",)


def is_loopback(host: str) -> bool:
    """True for localhost and the loopback addresses (127.0.0.0/8, ::1)."""
    if host in LOCAL_NAMES:
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def check_bindable(host: str, port: int) -> None:
    """InputError naming --host or --port unless (host, port) can be bound now (the server
    would otherwise fail at start with a log line and a non-contract exit code)."""
    try:
        family, kind, proto, _, addr = socket.getaddrinfo(host, port,
                                                          type=socket.SOCK_STREAM)[0]
    except socket.gaierror as exc:
        raise InputError("--host", f"cannot resolve {host!r} ({exc.strerror})") from None
    with socket.socket(family, kind, proto) as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            s.bind(addr)
        except OSError as exc:
            raise InputError("--port", f"cannot listen on {host}:{port} ({exc.strerror})"
                             ) from None


@command("serve")
def serve_cmd(
    host: str = typer.Option("127.0.0.1", "--host", help="address to bind (loopback unless "
                             "--allow-remote)"),
    port: int = typer.Option(8765, "--port", help="TCP port"),
    workers: int = typer.Option(2, "--workers", help="worker processes for plans and solves"),
    allow_remote: bool = typer.Option(False, "--allow-remote", help="allow a non-loopback "
                                      "--host: anyone who reaches it can run solves (no "
                                      "authentication, no TLS; see the README)"),
    preload: bool = typer.Option(True, "--preload/--no-preload", help="load the neural "
                                 "stages in each worker at start"),
) -> None:
    """Serve the operator console: open http://HOST:PORT/ in a browser."""
    if not is_loopback(host) and not allow_remote:
        raise InputError("--host", f"{host!r} is not a loopback address; the console has no "
                         "authentication: pass --allow-remote to expose it")
    if not 1 <= port <= 65535:
        raise InputError("--port", f"expected 1 to 65535 (got {port})")
    check_size("--workers", workers, MAX_WORKERS, "worker processes")
    check_bindable(host, port)
    import uvicorn

    from ..serve import ServeSettings, create_app

    app = create_app(ServeSettings(host=host, port=port, workers=workers, preload=preload))
    shown = f"[{host}]" if ":" in host else host
    console.print(f"intentguide console on http://{shown}:{port}/ (Ctrl-C to stop)",
                  markup=False)
    uvicorn.run(app, host=host, port=port, log_level="info")
