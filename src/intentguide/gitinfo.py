"""The code's version and the git state of the checkout holding this package: recorded in
every artefact (trajectory `version`, run.json, dataset manifests). Imports nothing of the
package but its version, so any layer may use it."""

from __future__ import annotations

import subprocess
from datetime import UTC, datetime
from functools import lru_cache
from pathlib import Path

from . import __version__

_GIT_TIMEOUT_S = 5.0


@lru_cache(maxsize=1)
def git_describe() -> str:
    """`git describe --always --dirty` of the checkout holding this package, else "unknown"
    (an installed wheel, no git, or a package directory outside the repository)."""
    pkg = Path(__file__).resolve().parent
    try:
        top = subprocess.run(["git", "rev-parse", "--show-toplevel"], cwd=pkg, text=True,
                             capture_output=True, timeout=_GIT_TIMEOUT_S)
        if top.returncode != 0 or not pkg.is_relative_to(Path(top.stdout.strip()).resolve()):
            return "unknown"
        out = subprocess.run(["git", "describe", "--always", "--dirty"], cwd=pkg, text=True,
                             capture_output=True, timeout=_GIT_TIMEOUT_S)
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return out.stdout.strip() if out.returncode == 0 and out.stdout.strip() else "unknown"


def code_version() -> str:
    """E.g. "intentguide 0.1.0 (a47cd51-dirty)": the package version plus the git state."""
    return f"intentguide {__version__} ({git_describe()})"


def utc_now() -> str:
    """Current UTC time, ISO 8601 to the second."""
    return datetime.now(UTC).replace(microsecond=0).isoformat()
