"""The project's user-facing error types: bad input, reported as one line (exit 2), and a
refused export of a trajectory that is not a valid plan (exit 3)."""

from __future__ import annotations


class FieldError(Exception):
    """An error about one field: `field` names it, `text` says what is wrong in one line;
    picklable (a worker process's error reaches the parent intact)."""

    def __init__(self, field: str, text: str) -> None:
        self.field = field
        self.text = text
        super().__init__(f"{field}: {text}")

    def __reduce__(self) -> tuple[type[FieldError], tuple[str, str]]:
        return (type(self), (self.field, self.text))


class InputError(FieldError, ValueError):
    """Bad user input. The message is one line that names the field and what was expected."""

    @property
    def expected(self) -> str:
        return self.text


class ExportRefused(FieldError):
    """A trajectory that is not a valid plan, exported without asking for it
    (`export.validity`; the CLI's exit 3, the API's 409): `field` names what is wrong,
    `reason` says it in one line."""

    @property
    def reason(self) -> str:
        return self.text
