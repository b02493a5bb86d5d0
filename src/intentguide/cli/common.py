"""Shared CLI plumbing: the typer app, the one-line error rule (field -> flag), output
helpers and `read_trajectory`, the one reader of trajectory files for the CLI."""

from __future__ import annotations

import os
import re
import sys
import tempfile
from collections.abc import Callable
from functools import wraps
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeVar

import typer
from rich.console import Console
from typer._click import exceptions as click_exc  # typer vendors its own click

from ..astro.constants import MIN_IMPULSE_DEFAULT_MPS, MIN_IMPULSE_MAX_MPS
from ..errors import InputError
from ..safety.draws import MC_METHOD_DEFAULT

if TYPE_CHECKING:  # the trajectory type is imported by the verbs that read one
    from ..scp.trajectory import Trajectory

# rich_markup_mode=None: plain help text, so that units and examples in square brackets
# ("[m/s]", "[[r,t,n], ...]") are printed as written instead of being read as rich markup.
app = typer.Typer(add_completion=False, no_args_is_help=True, rich_markup_mode=None,
                  help="Intent-aligned spacecraft guidance: reasoning -> waypoints -> safe SCP.")
console = Console(stderr=False)
err_console = Console(stderr=True)

F = TypeVar("F", bound=Callable[..., Any])


def _print_version(value: bool) -> None:
    if value:
        from .. import VERSION_STRING

        print(VERSION_STRING)
        raise typer.Exit(code=0)


@app.callback()
def _root(version: bool = typer.Option(False, "--version", is_eager=True,
                                       callback=_print_version,
                                       help="print the version and exit")) -> None:
    """Intent-aligned spacecraft guidance: reasoning -> waypoints -> safe SCP."""


def fail(field: str, expected: str) -> None:
    """Raise the project's bad-input error (one line on stderr, exit code 2)."""
    raise InputError(field, expected)


def positive(name: str, v: int, zero_ok: bool = False) -> None:
    """InputError unless v >= 1 (or >= 0 with zero_ok)."""
    if v < (0 if zero_ok else 1):
        raise InputError(name, f"must be a {'non-negative' if zero_ok else 'positive'} "
                         f"integer (got {v})")


def mission_and_scp(mission: str | None, max_iterations: int | None) -> dict[str, Any]:
    """Check --mission and --max-iterations of a dataset command; the SCP overrides."""
    from ..vocab import MISSIONS

    if mission is not None and mission not in MISSIONS:
        raise InputError("--mission", f"unknown mission {mission!r} (expected one of "
                         f"{', '.join(MISSIONS)})")
    scp: dict[str, Any] = {}
    if max_iterations is not None:
        positive("--max-iterations", max_iterations)
        scp["max_iterations"] = max_iterations
    return scp


# The one place where the library's field names become command-line flags: an InputError
# raised below the CLI names a field (`out_dir`, `seed`, `behaviors[2]`); the user reads the
# flag. A field quoted in backticks inside the message (`force`) is mapped the same way.
FLAGS: dict[str, str] = {
    "out_dir": "--out", "data_dir": "--data", "model_dir": "--model", "seed": "--seed",
    "cases": "--cases", "workers": "--workers", "backend": "--backend",
    "address": "--address", "force": "--force", "reasoning": "--reasoning",
    "waypointer": "--waypointer", "intent": "--intent", "behaviors": "--behaviors",
    "plan": "--plan", "candidates": "--candidates", "base_model": "--base-model",
    "load_in_4bit": "--load-in-4bit", "annotator": "--annotator",
    "openai_base_url": "--base-url", "openai_model": "--model", "device": "--device",
    "lora": "--lora", "epochs": "--epochs", "time_budget_min": "--time-budget-min",
    "samples_per_step": "--samples-per-step", "search": "--search", "mass_kg": "--mass-kg",
    "isp_s": "--isp-s", "drift_orbits": "--drift-orbits", "mc": "--mc", "mc_method": "--mc-method",
    "safety_model": "--safety-model", "waypoint_regions": "--waypoint-regions",
    "intent_file": "--intent-file",
    "min_impulse_mps": "--min-impulse-mps",
    "replan": "--replan", "missed_burn": "--missed-burn",
    "thrust_scale_sigma": "--thrust-scale-sigma", "nav_bias_sigma": "--nav-bias-sigma",
    "safe_mode": "--after-safe-mode", "error_scale": "--error-scale",
    "replan_waypoints": "--replan-waypoints",
}
_FIELD = re.compile(r"^([a-z_0-9]+)(\[.*)?$")
_QUOTED = re.compile(r"`([a-z_0-9]+)`")


def flag_of(field: str) -> str:
    """The CLI flag of a library field name (`behaviors[2]` -> `--behaviors[2]`); a field
    that no flag sets (a file's `scenario.x0_roe_m`) stays as it is."""
    m = _FIELD.match(field)
    if m is None or m.group(1) not in FLAGS:
        return field
    return FLAGS[m.group(1)] + (m.group(2) or "")


def user_message(exc: InputError) -> str:
    """`FLAG: expected` with the library's field names replaced by the CLI's flags."""
    expected = _QUOTED.sub(lambda m: FLAGS.get(m.group(1), m.group(0)), exc.expected)
    return f"{flag_of(exc.field)}: {expected}"


def user_line(text: str) -> str:
    """A library line for the terminal (a warning, a note): option names in backticks
    become the CLI's flags, as in `user_message`."""
    return _QUOTED.sub(lambda m: FLAGS.get(m.group(1), m.group(0)), text)


DEBUG_ENV = "INTENTGUIDE_DEBUG"
"""Set to 1 to see the Python traceback of an internal error instead of its one line."""
EXIT_OK, EXIT_INTERNAL, EXIT_BAD_INPUT, EXIT_NOT_CONVERGED = 0, 1, 2, 3
"""Exit codes (interfaces.md "Exit codes"): 0 success (plan/solve: converged and, where
run, verified; verify: every check passed); 3 the files were written but the trajectory
did not converge or failed verification; 2 bad input, nothing written; 1 internal error."""
EXIT_CODES_HELP = ("Exit codes: 0 success (converged and, where run, verified); 3 files "
                   "written but the trajectory did not converge or failed verification; "
                   "2 bad input (nothing written); 1 internal error.")


def _debug() -> bool:
    return os.environ.get(DEBUG_ENV, "") not in ("", "0")


def guarded(fn: F) -> F:
    """Map InputError to one line on stderr (fields named by their flags) and exit code 2;
    any other exception (a bug, an exhausted resource) to one line `error: internal error
    (...)` and exit code 1, the traceback only with INTENTGUIDE_DEBUG=1."""

    @wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            return fn(*args, **kwargs)
        except InputError as exc:
            print(f"error: {user_message(exc)}", file=sys.stderr)
            raise typer.Exit(code=EXIT_BAD_INPUT) from None
        except (typer.Exit, typer.Abort, click_exc.ClickException, KeyboardInterrupt):
            raise
        except Exception as exc:  # the top of the command: report the bug in one line, exit
            if _debug():
                raise
            what = " ".join(str(exc).split())[:200]
            print(f"error: internal error ({type(exc).__name__}{': ' + what if what else ''}; "
                  f"set {DEBUG_ENV}=1 for the traceback)", file=sys.stderr)
            raise typer.Exit(code=EXIT_INTERNAL) from None

    return wrapper  # type: ignore[return-value]


def command(*args: Any, **kwargs: Any) -> Callable[[F], F]:
    """`@command("name")` = app.command with the error rule applied."""

    def deco(fn: F) -> F:
        app.command(*args, **kwargs)(guarded(fn))
        return fn

    return deco


def main(argv: list[str] | None = None) -> None:
    """Console-script entry point. Usage errors of typer/click are reported in one line
    (naming the option) with exit code 2, like every other bad input."""
    try:
        rc = app(args=argv, standalone_mode=False)
    except click_exc.NoArgsIsHelpError as exc:  # bare `intentguide`: the help, as click does
        print(exc.format_message(), file=sys.stderr)
        sys.exit(2)
    except click_exc.UsageError as exc:
        hint = f" (see '{exc.ctx.command_path} --help')" if exc.ctx is not None else ""
        print(f"error: {exc.format_message()}{hint}", file=sys.stderr)
        sys.exit(2)
    except (typer.Abort, KeyboardInterrupt):
        print("interrupted", file=sys.stderr)
        sys.exit(130)
    except typer.Exit as exc:
        sys.exit(exc.exit_code)
    except BrokenPipeError:  # e.g. `intentguide --help | head`
        sys.stderr.close()
        sys.exit(0)
    sys.exit(rc if isinstance(rc, int) else 0)


# --- output paths ----------------------------------------------------------------
def _nearest_existing(path: Path, flag: str) -> Path:
    """The nearest existing ancestor of path (path itself if it exists); InputError if an
    existing component on the way is a file (`afile/t.json`)."""
    p = path.absolute()
    for q in (p, *p.parents):
        if q.exists() or q.is_symlink():
            if q != p and not q.is_dir():
                raise InputError(flag, f"cannot write {str(path)!r}: {str(q)!r} is a file, "
                                 "not a folder")
            return q
    return Path(p.anchor)


def _probe_writable(folder: Path, path: Path, flag: str) -> None:
    """InputError unless a file can be created (and is then removed) in folder."""
    try:
        fd, tmp = tempfile.mkstemp(prefix=".intentguide-probe.", dir=folder)
    except OSError as exc:
        raise InputError(flag, f"cannot write {str(path)!r}: {exc.strerror or exc} "
                         f"in {str(folder)!r}") from None
    os.close(fd)
    os.unlink(tmp)


def check_out_file(path: Path | None, flag: str = "--out") -> None:
    """Before any work: path can be written as a file (not a folder, no file among its
    parents, its nearest existing folder writable); InputError naming flag otherwise."""
    if path is None:
        return
    base = _nearest_existing(path, flag)
    if base == path.absolute():
        if path.is_dir():
            raise InputError(flag, f"{str(path)!r} is a folder, expected a file")
        base = base.parent
    _probe_writable(base, path, flag)


def check_out_dir(path: Path, flag: str = "--out") -> None:
    """Before any work: path is, or can be created as, a writable folder."""
    base = _nearest_existing(path, flag)
    if base == path.absolute() and not path.is_dir():
        raise InputError(flag, f"{str(path)!r} is a file, expected a folder")
    _probe_writable(base, path, flag)


def check_size(flag: str, value: int, limit: int, what: str, zero_ok: bool = False) -> None:
    """InputError unless 1 (0 with zero_ok) <= value <= limit (a documented size limit,
    `limits`)."""
    positive(flag, value, zero_ok)
    if value > limit:
        raise InputError(flag, f"at most {limit:,} {what} (got {value:,})")


def check_workers(workers: int) -> None:
    """`--workers` in [1, limits.MAX_WORKERS]."""
    from ..limits import MAX_WORKERS

    check_size("--workers", workers, MAX_WORKERS, "worker processes")


SAFETY_MODEL_HELP = ("passive-safety model: separation (the best separating plane per "
                     "drift sample, execution error only where a burn is made) | paper "
                     "(the supplement's quadratic row, the fixed execution error at every "
                     "node)")
REGIONS_HELP = ("waypoints the optimizer may move inside their domain boxes: learned (the "
                "stages' waypoints; the default of plan) | all | none (pinned; the "
                "default of solve and of plan --waypoints)")
MISSED_HELP = ("also certify the free drift when any burn is missed (from the state "
               "before it, navigation error only)")


MIN_IMPULSE_OPTION: Any = typer.Option(
    None, "--min-impulse-mps", help="minimum impulse [m/s], in [0, "
    f"{MIN_IMPULSE_MAX_MPS:g}] (e.g. the thruster's minimum impulse bit): smaller impulses "
    "are removed from the burn plan that is exported and counted (the kept burns "
    "retargeted to the waypoints, the trajectory re-verified); default "
    f"{MIN_IMPULSE_DEFAULT_MPS:g} (solver round-off), for export and metrics the "
    "trajectory's recorded one")
MC_METHOD_OPTION: Any = typer.Option(
    MC_METHOD_DEFAULT, "--mc-method", help="how the truth Monte Carlo propagates its draws: "
    "tangent (the nominal drift integrated, each draw on the truth's tangent map about it) | "
    "nonlinear (every draw integrated)")


class SolveOptions:
    """The solve options of `plan` and `solve`, one definition each (the verbs' parameter
    defaults: `drift_orbits: float | None = SolveOptions.drift_orbits`)."""

    drift_orbits: Any = typer.Option(
        None, "--drift-orbits", help="passive-safety horizon H [chief orbits] of free drift "
        "after every burn, in (0, 32] (default: the scenario's, 1; 16 = a day at the "
        "ISS-like chief)")
    safety_model: Any = typer.Option("separation", "--safety-model", help=SAFETY_MODEL_HELP)
    waypoint_regions: Any = typer.Option(None, "--waypoint-regions", help=REGIONS_HELP)
    missed_burn_safe: Any = typer.Option(False, "--missed-burn-safe", help=MISSED_HELP)
    min_impulse_mps: Any = MIN_IMPULSE_OPTION



# --- trajectory files ----------------------------------------------------------------
def read_trajectory(path: str | Path) -> Trajectory:
    """A trajectory JSON file (intentguide.trajectory/1), checked as every front end checks
    one (`scp.trajectory.Trajectory.from_json`)."""
    from ..schemas import read_json
    from ..scp.trajectory import Trajectory

    return Trajectory.from_json(read_json(path, "trajectory"))


def fmt_value(v: Any) -> str:
    """A table cell: floats to 6 significant digits."""
    if isinstance(v, bool) or v is None:
        return str(v)
    if isinstance(v, float):
        return f"{v:.6g}"
    return str(v)


def case_progress(label: str, every_s: float = 20.0) -> Callable[[int, int], None]:
    """A `progress(done, total)` callback that prints `label: done/total cases, rate` to
    stderr at most every `every_s` seconds, and at the end."""
    import time

    t0 = time.perf_counter()
    last = [0.0]

    def progress(done: int, total: int) -> None:
        now = time.perf_counter()
        if now - last[0] > every_s or done == total:
            last[0] = now
            rate = done / max(now - t0, 1e-9)
            print(f"{label}: {done}/{total} cases, {rate:.2f} cases/s", file=sys.stderr,
                  flush=True)

    return progress
