"""File schemas (docs/FORMATS.md) as pydantic models; all input validation lives here.

Readers raise `InputError` with one line naming the field (e.g. `scenario.chief.e`).
Writers go through `write_json_atomic` (temporary file + rename): no partial files.
"""

from __future__ import annotations

import json
import math
import os
import tempfile
from pathlib import Path
from typing import Annotated, Any, Final, Literal, TypeVar

from pydantic import (
    AfterValidator,
    BaseModel,
    ConfigDict,
    Field,
    ValidationError,
    ValidationInfo,
    field_validator,
)

from .astro.constants import DT_S, MIN_PERIGEE_ALTITUDE_M, R_E_M
from .errors import InputError
from .vocab import BEHAVIORS, DOMAINS, METRICS, MISSIONS, STATUSES

SCENARIO_SCHEMA: Final = "intentguide.scenario/1"
PLAN_SCHEMA: Final = "intentguide.plan/1"
WAYPOINTS_SCHEMA: Final = "intentguide.waypoints/1"
TRAJECTORY_SCHEMA: Final = "intentguide.trajectory/1"


def _finite(v: float) -> float:
    if not math.isfinite(v):
        raise ValueError("must be a finite number")
    return v


Finite = Annotated[float, AfterValidator(_finite)]
Vec6 = Annotated[list[Finite], Field(min_length=6, max_length=6)]
Vec3 = Annotated[list[Finite], Field(min_length=3, max_length=3)]
Behavior = Literal[BEHAVIORS]  # type: ignore[valid-type]
Domain = Literal[DOMAINS]  # type: ignore[valid-type]
Mission = Literal[MISSIONS]  # type: ignore[valid-type]
Metric = Literal[METRICS]  # type: ignore[valid-type]
Status = Literal[STATUSES]  # type: ignore[valid-type]
Source = Literal["heuristic", "neural", "operator"]
EciFrame = Literal["GCRF", "EME2000"]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False)


class _File(_Strict):
    """A file format: its `schema` key is the field `schema_` (read by either name)."""

    model_config = ConfigDict(populate_by_name=True)


MIN_PERIGEE_RADIUS_M = R_E_M + MIN_PERIGEE_ALTITUDE_M
"""Smallest perigee radius a(1 - e) of a chief orbit [m] (astro.constants)."""


def perigee_problem(a_m: float, e: float) -> str | None:
    """Why the orbit (a, e) cannot be a chief's (its perigee below the minimum altitude),
    or None when it can."""
    rp = a_m * (1.0 - e)
    if rp >= MIN_PERIGEE_RADIUS_M:
        return None
    return (f"puts the perigee a(1 - e) = {rp:.7g} m at {(rp - R_E_M) / 1e3:.4g} km altitude, "
            f"below the minimum perigee altitude {MIN_PERIGEE_ALTITUDE_M / 1e3:g} km above "
            f"Earth's radius {R_E_M} m")


class Chief(_Strict):
    """Mean Keplerian elements of the chief (target) at t0; angles in degrees. The orbit's
    perigee lies at least MIN_PERIGEE_ALTITUDE_M above the Earth's radius."""

    a_m: Finite = Field(description="semi-major axis [m]")
    e: Finite = Field(description="eccentricity [-]")
    i_deg: Finite
    raan_deg: Finite
    argp_deg: Finite
    mean_anomaly_deg: Finite

    @field_validator("a_m")
    @classmethod
    def _a_above_earth(cls, v: float) -> float:
        if v < MIN_PERIGEE_RADIUS_M:
            raise ValueError(f"must be at least Earth's radius {R_E_M} m + the minimum "
                             f"perigee altitude {MIN_PERIGEE_ALTITUDE_M / 1e3:g} km")
        return v

    @field_validator("e")
    @classmethod
    def _e_elliptic(cls, v: float, info: ValidationInfo) -> float:
        if not 0.0 <= v < 1.0:
            raise ValueError("must lie in [0, 1)")
        a = info.data.get("a_m")  # absent when a_m itself was refused
        problem = perigee_problem(a, v) if a is not None else None
        if problem is not None:
            raise ValueError(f"with a_m = {a:.7g} m {problem}")
        return v

    @field_validator("i_deg")
    @classmethod
    def _i_range(cls, v: float) -> float:
        if not 0.0 < v < 180.0:
            raise ValueError("must lie in (0, 180) deg (qnsROE need sin i != 0)")
        return v


DEFAULT_CHIEF = {"a_m": 6738140.0, "e": 5.581e-4, "i_deg": 51.64, "raan_deg": 301.04,
                 "argp_deg": 26.18, "mean_anomaly_deg": 0.0}


class Scenario(_File):
    schema_: Literal["intentguide.scenario/1"] = Field(SCENARIO_SCHEMA, alias="schema")
    chief: Chief
    x0_roe_m: Vec6
    r_koz_m: Finite = Field(gt=0.0)
    beta: Finite = Field(gt=0.0)
    dt_s: Finite = Field(DT_S, gt=0.0)
    mission: Mission | None = None
    intent: list[Metric] | None = None
    epoch_utc: str | None = Field(None, description="ISO 8601 UTC instant of t = 0")
    eci_frame: EciFrame = Field("GCRF", description="inertial frame of the chief elements "
                                "and of absolute states (J2 about its z axis)")
    input: dict[str, Any] | None = Field(None, description="the chief/deputy input forms "
                                         "as given, before scenario/inputs.py resolved them")

    # passive safety; the bound is safety.passive.DRIFT_ORBITS_MAX
    drift_orbits: Finite = Field(1.0, gt=0.0, le=32.0, description=(
        "passive-safety horizon H: free drift after every burn [chief orbits]"))
    koz_semi_axes_rtn_m: Vec3 | None = Field(None, description=(
        "RTN-aligned keep-out ellipsoid semi-axes [m]; when given it replaces the sphere "
        "r_koz_m for passive safety and the safety-margin metric (r_koz_m stays the "
        "radius of the observation region)"))

    @field_validator("epoch_utc")
    @classmethod
    def _epoch_iso(cls, v: str | None) -> str | None:
        from .astro.epochs import Epoch, EpochError  # lazy: keeps `--help` light (erfa)

        if v is not None:
            try:
                Epoch.parse(v)
            except EpochError as exc:
                raise ValueError(str(exc)) from None
        return v

    @field_validator("koz_semi_axes_rtn_m")
    @classmethod
    def _koz_positive(cls, v: list[float] | None) -> list[float] | None:
        if v is not None and min(v) <= 0.0:
            raise ValueError("semi-axes must be > 0 m")
        return v

    @field_validator("intent")
    @classmethod
    def _intent_perm(cls, v: list[str] | None) -> list[str] | None:
        if v is not None and sorted(v) != sorted(METRICS):
            raise ValueError(f"must be a permutation of {', '.join(METRICS)}")
        return v


class Plan(_File):
    schema_: Literal["intentguide.plan/1"] = Field(PLAN_SCHEMA, alias="schema")
    reasoning: str = ""
    tf_s: Finite = Field(gt=0.0)
    b_seq: list[Behavior] = Field(min_length=1)
    source: Source = "operator"


class Waypoint(_Strict):
    behavior: Behavior
    domain: Domain
    roe_m: Vec6
    steps: int = Field(ge=1)


class Waypoints(_File):
    schema_: Literal["intentguide.waypoints/1"] = Field(WAYPOINTS_SCHEMA, alias="schema")
    dt_s: Finite = Field(DT_S, gt=0.0)
    waypoints: list[Waypoint] = Field(min_length=1)
    source: Source = "operator"


class Metrics(BaseModel):
    fuel_mps: float
    time_s: float
    observation: float
    observation_steps: int
    safety_margin_m: float
    reward: float
    reward_lambda: float


class SolverInfo(BaseModel):
    iterations: int = 0
    wall_s: float = 0.0
    history: list[dict[str, Any]] = Field(default_factory=list)
    model_config = ConfigDict(extra="allow")


class Trajectory(BaseModel):
    """Optimizer / propagator output. Extra keys (e.g. truth_rtn_m) are allowed."""

    schema_: Literal["intentguide.trajectory/1"] = Field(TRAJECTORY_SCHEMA, alias="schema")
    scenario: dict[str, Any]
    plan: dict[str, Any] | None = None
    waypoints: dict[str, Any] | None = None
    status: Literal[STATUSES + ("propagated",)]  # type: ignore[valid-type]
    t_s: list[float]
    roe_m: list[list[float]]
    dv_rtn_mps: list[list[float]]
    rtn_m: list[list[float]]
    rtn_mps: list[list[float]]
    metrics: Metrics | None = None
    solver: SolverInfo | None = None
    version: str
    model_config = ConfigDict(extra="allow", populate_by_name=True)


CANDIDATES_SCHEMA: Final = "intentguide.candidates/1"


class Candidate(_Strict):
    """One evaluated proposal of the decision stage (interfaces.md, "Candidates JSON")."""

    b_seq: list[Behavior] = Field(min_length=1)
    tf_s: Finite = Field(gt=0.0)
    rank: int = Field(ge=0, description="proposal rank, 0 = the proposer's first answer")
    score: Finite | None = Field(None, description="proposer's score (log-likelihood "
                                 "[nats] for the neural reasoner; null for heuristic)")
    status: Literal[STATUSES]  # type: ignore[valid-type]
    metrics: Metrics | None = None
    diagnosis: str = ""


class Candidates(_File):
    """What the decision stage evaluated and which one it chose (null: none converged)."""

    schema_: Literal["intentguide.candidates/1"] = Field(CANDIDATES_SCHEMA, alias="schema")
    intent: list[Metric] = Field(min_length=4, max_length=4)
    chosen: int | None = Field(ge=0)
    candidates: list[Candidate] = Field(min_length=1)


# --- reading -------------------------------------------------------------------------
M = TypeVar("M", bound=BaseModel)


def _loc(prefix: str, loc: tuple[Any, ...]) -> str:
    out = prefix
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        elif part == "schema_":
            out += ".schema"
        else:
            out += f".{part}"
    return out


def error_line(prefix: str, err: ValidationError) -> InputError:
    """First validation error as one InputError naming the field."""
    first = err.errors()[0]
    loc = tuple(p for p in first["loc"] if not (isinstance(p, str) and p.startswith("function-")))
    msg = first["msg"].replace("Value error, ", "").replace("\n", " ")
    if first["type"] == "missing":
        msg = "is required"
    elif first["type"] == "literal_error" and loc and loc[-1] == "schema_":
        msg = f"expected {first['ctx']['expected']}"
    elif first["type"] in ("too_short", "too_long"):
        ctx = first.get("ctx", {})
        want = ctx.get("min_length") if first["type"] == "too_short" else ctx.get("max_length")
        msg = f"expected a list of length {want}, got length {ctx.get('actual_length')}"
        if loc and loc[-1] in ("waypoints", "b_seq"):
            msg = "must not be empty"
        return InputError(_loc(prefix, loc), msg)
    got = first.get("input")
    if isinstance(got, (int, float, str)) and len(str(got)) < 60:
        msg += f" (got {got!r})"
    return InputError(_loc(prefix, loc), msg)


def require_schema(data: Any, model: type[BaseModel], prefix: str) -> None:
    """InputError `PREFIX.schema` when data is an object of a file format that names its
    format in a `schema` key (docs/FORMATS.md) and has none; models without one pass."""
    field = model.model_fields.get("schema_")
    if field is None or not isinstance(data, dict) or "schema" in data:
        return
    raise InputError(f"{prefix}.schema", f"is required (expected {field.default})")


def parse_model(data: Any, model: type[M], prefix: str, strict: bool = False) -> M:
    """Validate data; strict=True (every file read, see read_model) takes JSON types as
    they are: no "30" for a number, no true for 1.0, no 2.0 or 2.5 for an integer; a
    JSON integer is a number; and a file format's `schema` key is required
    (`require_schema`)."""
    if strict:
        require_schema(data, model, prefix)
    try:
        return model.model_validate(data, strict=strict)
    except ValidationError as err:
        raise error_line(prefix, err) from None


MAX_JSON_DEPTH = 64
"""Deepest nesting of arrays and objects in a file or request body (the deepest format,
a trajectory's solver history, is 4 levels)."""


class _Duplicates(dict):  # type: ignore[type-arg]
    """A decoded JSON object that repeated a key (`loads_json` refuses it)."""

    def __init__(self, pairs: list[tuple[str, Any]], repeated: str) -> None:
        super().__init__(pairs)
        self.repeated = repeated


def _object(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    seen: set[str] = set()
    for k, _ in pairs:
        if k in seen:
            return _Duplicates(pairs, k)
        seen.add(k)
    return dict(pairs)


def _check_tree(data: Any, prefix: str, root: str) -> None:
    """InputError for an object with a repeated key (named by its path below `root`) or
    nesting deeper than MAX_JSON_DEPTH (naming `prefix`); iterative, so any depth is
    walked."""
    stack: list[tuple[Any, str, int]] = [(data, root, 0)]
    while stack:
        node, path, depth = stack.pop()
        if isinstance(node, dict | list) and depth >= MAX_JSON_DEPTH:
            raise InputError(prefix, f"is nested too deeply (more than {MAX_JSON_DEPTH} "
                             "levels of arrays and objects)")
        if isinstance(node, _Duplicates):
            raise InputError(_key(path, node.repeated), "appears twice in one object (each "
                             "key at most once)")
        if isinstance(node, dict):
            stack.extend((v, _key(path, k), depth + 1) for k, v in node.items())
        elif isinstance(node, list):
            stack.extend((v, f"{path}[{j}]", depth + 1) for j, v in enumerate(node))


def _key(path: str, key: str) -> str:
    return f"{path}.{key}" if path else key


def loads_json(text: str, prefix: str, what: str, root: str | None = None,
               **kwargs: Any) -> Any:
    """Decode JSON text (a file's or a request body's, named `what` in the messages):
    InputError naming `prefix` when it is not JSON or nested too deeply, naming the key
    (its path below `root`, default prefix) when an object repeats one. kwargs go to
    json.loads (parse_constant)."""
    try:
        data = json.loads(text, object_pairs_hook=_object, **kwargs)
    except RecursionError:  # e.g. 100,000 nested arrays: deeper than the decoder's stack
        raise InputError(prefix, f"{what} is nested too deeply to be read as JSON (more "
                         f"than {MAX_JSON_DEPTH} levels)") from None
    except InputError:
        raise
    except ValueError as exc:
        raise InputError(prefix, f"{what} is not valid JSON ({exc})") from None
    _check_tree(data, prefix, prefix if root is None else root)
    return data


def read_json(path: str | Path, prefix: str) -> Any:
    """Parse a JSON file (`loads_json`: no repeated key, at most MAX_JSON_DEPTH levels).
    NaN/Infinity literals are read as floats so that validation can name the field that
    holds them (the models reject non-finite numbers)."""
    p = Path(path)
    try:
        text = p.read_text()
    except OSError as exc:
        raise InputError(prefix, f"cannot read file {str(p)!r}: {exc.strerror}") from None
    except UnicodeDecodeError:
        raise InputError(prefix, f"{str(p)!r} is not a UTF-8 JSON file") from None
    return loads_json(text, prefix, repr(str(p)))


def read_model(path: str | Path, model: type[M], prefix: str) -> M:
    """A file of `model`'s schema, its JSON types taken strictly (parse_model)."""
    return parse_model(read_json(path, prefix), model, prefix, strict=True)


def default_scenario() -> Scenario:
    """The built-in default scenario (`--scenario default`), docs/FORMATS.md."""
    return Scenario.model_validate({
        "schema": SCENARIO_SCHEMA, "chief": DEFAULT_CHIEF,
        "x0_roe_m": [0.0, 180.0, 0.0, 50.0, 0.0, 50.0], "r_koz_m": 30.0, "beta": 1.0,
        "dt_s": DT_S, "mission": "circumnavigation",
        "intent": ["safety_margin", "fuel", "time", "observation"]})


def dump(model: BaseModel) -> dict[str, Any]:
    return model.model_dump(mode="json", by_alias=True, exclude_none=False)


# --- writing -------------------------------------------------------------------------
def write_bytes_atomic(path: str | Path, data: bytes) -> Path:
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{p.name}.", suffix=".tmp", dir=p.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp creates 0600; give the usual file mode
        os.replace(tmp, p)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return p


def json_safe(obj: Any) -> Any:
    """obj with non-finite floats replaced by None (strict JSON, e.g. for the solver
    history whose not-computed fields are NaN)."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_safe(v) for v in obj]
    return obj


def write_json_atomic(path: str | Path, obj: Any) -> Path:
    if isinstance(obj, BaseModel):
        obj = dump(obj)
    return write_bytes_atomic(path, (json.dumps(obj, indent=1, allow_nan=False) + "\n").encode())


def export_json_schemas(out_dir: str | Path) -> list[Path]:
    """Write the JSON Schema of each file format to out_dir (docs/schemas/)."""
    out = []
    for name, model in (("scenario", Scenario), ("plan", Plan), ("waypoints", Waypoints),
                        ("trajectory", Trajectory), ("candidates", Candidates)):
        schema = model.model_json_schema(by_alias=True)
        out.append(write_json_atomic(Path(out_dir) / f"{name}.schema.json", schema))
    return out
