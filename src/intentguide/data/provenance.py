"""Where an artefact came from: the code version and the time, recorded next to it
(`gitinfo`'s, here for the data and learning packages)."""

from __future__ import annotations

from ..gitinfo import code_version, git_describe, utc_now

__all__ = ["code_version", "git_describe", "utc_now"]
