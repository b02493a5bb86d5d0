"""The project's one user-facing error type: bad input, reported as one line (exit 2)."""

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
