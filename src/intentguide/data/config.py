"""The dataset's typed config and its columns (schema `intentguide.dataset/1`).

The config is everything the content of the dataset depends on: count, seed, shard size,
mission, the scenario distribution (`scenario.sampling.DISTRIBUTIONS`; recorded only when
it is not the paper's, so the paper datasets' configs are those of before), the full SCP
settings and the reward's lambda. It is saved in the manifest; a
rerun into the same directory must present the same config (resume), and the number of
workers or the backend is deliberately not part of it (the content does not depend on it).
"""

from __future__ import annotations

from dataclasses import asdict, fields
from typing import TYPE_CHECKING, Any, Final, Literal

import pyarrow as pa
from pydantic import BaseModel, ConfigDict, Field, field_validator

from ..astro.constants import DT_S
from ..metrics import REWARD_LAMBDA
from ..scenario import sampling as sp
from ..schemas import DEFAULT_CHIEF, Finite, Mission
from ..scp.solver import PAPER_SETTINGS, SCPSettings

DATASET_SCHEMA: Final = "intentguide.dataset/1"
DEFAULT_SHARD_SIZE = 500


def fixed_parameters(distribution: str = "paper") -> dict[str, Any]:
    """Scenario parameters common to every sample, fixed by scenario.sampling (Table 4):
    recorded in the manifest, not settable. The broad distribution fixes only RAAN and the
    argument of perigee (each row has its chief and dt: BROAD_FIELDS)."""
    if distribution == "broad":
        return {"distribution": "broad",
                "chief": {k: DEFAULT_CHIEF[k] for k in ("raan_deg", "argp_deg")},
                "ranges": {"altitude_km": list(sp.BROAD_ALTITUDE_KM),
                           "i_deg": list(sp.BROAD_INCLINATION_DEG),
                           "e": list(sp.BROAD_ECCENTRICITY),
                           "r_koz_m": list(sp.BROAD_R_KOZ_M), "beta": list(sp.BROAD_BETA),
                           "steps_per_orbit": sp.BROAD_STEPS_PER_ORBIT}}
    return {"dt_s": DT_S, "chief": {k: v for k, v in DEFAULT_CHIEF.items()
                                    if k != "mean_anomaly_deg"}}


def _json_value(v: Any) -> Any:
    return list(v) if isinstance(v, tuple) else v


def default_scp_settings() -> dict[str, Any]:
    """The paper's problem (`scp.solver.PAPER_SETTINGS`: pinned waypoints, the paper's
    safety row) as a JSON-ready dict (tuples as lists): the datasets are the paper's."""
    return {k: _json_value(v) for k, v in asdict(PAPER_SETTINGS).items()}


def full_scp_settings(v: Any) -> dict[str, Any]:
    """Validator of a config's `scp` field: overrides merged into the full default set, so
    the recorded config names every setting the content depends on."""
    if not isinstance(v, dict):
        raise ValueError("expected a mapping of SCPSettings fields")
    names = {f.name for f in fields(SCPSettings)}
    unknown = sorted(set(v) - names)
    if unknown:
        raise ValueError(f"unknown SCP setting(s) {', '.join(unknown)} (expected some of "
                         f"{', '.join(sorted(names))})")
    full = default_scp_settings()
    full.update({k: _json_value(val) for k, val in v.items()})
    return full


class ScpConfig(BaseModel):
    """Base of the dataset configs: their `scp` field (declared by each subclass, so it
    keeps its place in the recorded config) holds every SCPSettings field, overrides merged
    into the defaults; settings() rebuilds the SCPSettings."""

    if TYPE_CHECKING:
        scp: dict[str, Any]

    _full_settings = field_validator("scp", mode="before", check_fields=False)(
        full_scp_settings)

    def settings(self) -> SCPSettings:
        kw: dict[str, Any] = {k: tuple(v) if isinstance(v, list) else v
                              for k, v in self.scp.items()}
        return SCPSettings(**kw)

    def to_json(self) -> dict[str, Any]:
        return self.model_dump(mode="json", by_alias=True)


class DatagenConfig(ScpConfig):
    """What a dataset's content depends on (see the module docstring)."""

    model_config = ConfigDict(extra="forbid", frozen=True, populate_by_name=True,
                              allow_inf_nan=False)

    schema_: Literal["intentguide.dataset/1"] = Field(DATASET_SCHEMA, alias="schema")
    count: int = Field(ge=1, description="number of samples, indices 0..count-1")
    seed: int = Field(ge=0)
    shard_size: int = Field(DEFAULT_SHARD_SIZE, ge=1)
    mission: Mission | None = Field(None, description="None: the mission is drawn per sample")
    distribution: Literal["paper", "broad"] = Field(
        "paper", description="scenario distribution (scenario.sampling.DISTRIBUTIONS)")
    scp: dict[str, Any] = Field(default_factory=default_scp_settings,
                                description="all SCPSettings fields (overrides merged in)")
    reward_lambda: Finite = Field(REWARD_LAMBDA, ge=0.0)

    def to_json(self) -> dict[str, Any]:
        out = super().to_json()
        if out.get("distribution") == "paper":  # configs of paper datasets as before
            del out["distribution"]
        return out

    @property
    def n_shards(self) -> int:
        return -(-self.count // self.shard_size)

    def shard_range(self, k: int) -> range:
        """Indices of shard k: [k S, min((k + 1) S, count))."""
        return range(k * self.shard_size, min((k + 1) * self.shard_size, self.count))


# --- columns -------------------------------------------------------------------------
_F, _I, _S = pa.float64(), pa.int64(), pa.string()
DETERMINISTIC_FIELDS: tuple[tuple[str, pa.DataType], ...] = (
    # X: scenario and plan
    ("index", _I), ("seed", _I), ("mission", _S), ("chief_mean_anomaly_deg", _F),
    ("r_koz_m", _F), ("beta", _F), ("x0_roe_m", pa.list_(_F)), ("intent", pa.list_(_S)),
    ("b_seq", pa.list_(_S)), ("tf_s", _F), ("n_steps", _I),
    # y: the waypoints, K x 6 flattened row-major, with their steps and domains
    ("wp_roe_m", pa.list_(_F)), ("wp_steps", pa.list_(_I)), ("wp_domains", pa.list_(_S)),
    # the SCP rollout and R
    ("status", _S), ("iterations", _I), ("fuel_mps", _F), ("time_s", _F),
    ("observation", _F), ("observation_steps", _I), ("safety_margin_m", _F), ("reward", _F),
    ("max_violation", _F), ("diagnosis", _S),
)
BROAD_CHIEF_COLUMNS: tuple[tuple[str, str], ...] = (
    ("chief_a_m", "a_m"), ("chief_e", "e"), ("chief_i_deg", "i_deg"),
    ("chief_raan_deg", "raan_deg"), ("chief_argp_deg", "argp_deg"))
"""(column, chief field) of the broad distribution's per-row chief (mean elements)."""
BROAD_FIELDS: tuple[tuple[str, pa.DataType], ...] = (
    # the broad distribution's per-row chief and step (after the rest)
    *((c, _F) for c, _ in BROAD_CHIEF_COLUMNS), ("dt_s", _F),
)
NONDETERMINISTIC_FIELDS: tuple[tuple[str, pa.DataType], ...] = (
    ("wall_s", _F), ("time_conic_s", _F), ("time_linearize_s", _F),
)
DETERMINISTIC_COLUMNS = tuple(n for n, _ in DETERMINISTIC_FIELDS)
NONDETERMINISTIC_COLUMNS = tuple(n for n, _ in NONDETERMINISTIC_FIELDS)


def dataset_fields(distribution: str = "paper") -> tuple[tuple[str, pa.DataType], ...]:
    """Deterministic fields of a dataset of `distribution` (broad: BROAD_FIELDS added)."""
    return DETERMINISTIC_FIELDS + (BROAD_FIELDS if distribution == "broad" else ())


def deterministic_columns(distribution: str = "paper") -> tuple[str, ...]:
    return tuple(n for n, _ in dataset_fields(distribution))


def arrow_schema(distribution: str = "paper") -> pa.Schema:
    """The Arrow schema of a dataset of `distribution`."""
    return pa.schema([pa.field(n, t) for n, t in
                      dataset_fields(distribution) + NONDETERMINISTIC_FIELDS],
                     metadata={"schema": DATASET_SCHEMA})


def broad_columns(chief: dict[str, Any], dt_s: float) -> dict[str, Any]:
    """The BROAD_FIELDS values of a row from its chief (mean elements) and dt."""
    return {**{c: chief[f] for c, f in BROAD_CHIEF_COLUMNS}, "dt_s": dt_s}


def broad_chief(row: dict[str, Any]) -> tuple[dict[str, Any], float]:
    """(chief fields, dt_s) of a broad row: the inverse of `broad_columns`."""
    return {f: row[c] for c, f in BROAD_CHIEF_COLUMNS}, row["dt_s"]


def manifest_distribution(manifest: dict[str, Any]) -> str:
    """The distribution a dataset manifest's config names ("paper" when it names none)."""
    cfg = manifest.get("config") or {}
    return str(cfg.get("distribution", "paper")) if isinstance(cfg, dict) else "paper"


ARROW_SCHEMA = arrow_schema("paper")
