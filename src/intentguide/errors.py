"""The project's user-facing error types: bad input, reported as one line (exit 2), and a
refused export of a trajectory that is not a valid plan (exit 3)."""

from __future__ import annotations


class InputError(ValueError):
    """Bad user input. The message is one line that names the field and what was expected."""

    def __init__(self, field: str, expected: str) -> None:
        self.field = field
        self.expected = expected
        super().__init__(f"{field}: {expected}")

    def __reduce__(self) -> tuple[type[InputError], tuple[str, str]]:
        """Picklable (a worker process's InputError reaches the parent intact)."""
        return (type(self), (self.field, self.expected))


class ExportRefused(Exception):
    """A trajectory that is not a valid plan, exported without asking for it
    (`export.validity`; the CLI's exit 3, the API's 409): `field` names what is wrong,
    `reason` says it in one line."""

    def __init__(self, field: str, reason: str) -> None:
        self.field = field
        self.reason = reason
        super().__init__(f"{field}: {reason}")

    def __reduce__(self) -> tuple[type[ExportRefused], tuple[str, str]]:
        """Picklable (a worker process's refusal reaches the parent intact)."""
        return (type(self), (self.field, self.reason))
