"""Training arrays (X, y, R) from a rollout dataset (`intentguide.dataset/1`, `data/`).

Every shard the manifest lists is read with pyarrow. Only rows with status `converged` and
a finite reward are used (the paper trains on SCP solutions). Each row is rebuilt as a
Scenario (the manifest's fixed chief with the row's mean anomaly and the fixed dt; a
dataset of the broad distribution has its chief and dt per row, `data.config.BROAD_FIELDS`)
and a Plan, so
training and prediction share one encoder (`encoding`). A row whose plan is not
admissible or whose waypoints do not fit it (count, domains, windows, sum of steps, E/I
sign) is skipped and counted by reason, never silently. Several datasets (for example the
paper's and a broad one) are loaded one by one and concatenated; `parts` keeps each one's
identity for the model card.
"""

from __future__ import annotations

import collections
import hashlib
import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from ...astro.constants import N_MAX
from ...data.config import BROAD_FIELDS, broad_chief, manifest_distribution
from ...errors import InputError
from ...scenario.domains import (
    DOMAIN_TOL_M,
    distance_to_domain,
    distances,
    domain_scale,
    ei_sign,
)
from ...schemas import DEFAULT_CHIEF, SCENARIO_SCHEMA, Plan, Scenario, read_json
from ...vocab import DOMAINS
from .encoding import PlanSlots, encode_inputs, encode_targets, plan_slots

MANIFEST = "manifest.json"
COLUMNS = ("index", "mission", "chief_mean_anomaly_deg", "r_koz_m", "beta", "x0_roe_m",
           "b_seq", "tf_s", "n_steps", "wp_roe_m", "wp_steps", "wp_domains", "status",
           "reward")


@dataclass
class TrainingArrays:
    """X (n, INPUT_DIM), y (n, K_MAX, 3), mask / sign / sign_free (n, K_MAX), R (n,): all
    float32; index: the rows' dataset indices."""

    x: np.ndarray
    y: np.ndarray
    mask: np.ndarray
    sign: np.ndarray
    sign_free: np.ndarray
    reward: np.ndarray
    index: np.ndarray
    rows_total: int = 0
    rows_converged: int = 0
    skipped: dict[str, int] = field(default_factory=dict)
    manifest_sha256: str = ""
    manifest: dict[str, Any] = field(default_factory=dict)
    parts: list[dict[str, Any]] = field(default_factory=list)
    """Per dataset: dir, manifest_sha256, content_hash, config, rows, converged, used,
    skipped."""

    def __len__(self) -> int:
        return int(self.x.shape[0])

    def subset(self, idx: np.ndarray) -> TrainingArrays:
        return TrainingArrays(self.x[idx], self.y[idx], self.mask[idx], self.sign[idx],
                              self.sign_free[idx], self.reward[idx], self.index[idx])


def _read_manifest(d: Path) -> tuple[dict[str, Any], str]:
    p = d / MANIFEST
    if not d.is_dir():
        raise InputError("data_dir", f"{str(d)!r} is not a directory")
    if not p.is_file():
        raise InputError("data_dir", f"{str(d)!r} holds no {MANIFEST} (not a dataset)")
    raw = p.read_bytes()
    m = read_json(p, "data_dir")
    if not isinstance(m, dict) or not isinstance(m.get("shards"), list):
        raise InputError("data_dir", f"{str(p)!r} is not an intentguide dataset manifest")
    return m, hashlib.sha256(raw).hexdigest()


def read_rows(data_dir: str | Path) -> tuple[pa.Table, dict[str, Any], str]:
    """(table of COLUMNS (and a broad dataset's BROAD_FIELDS) over all listed shards,
    manifest, sha256 of manifest.json)."""
    d = Path(data_dir)
    manifest, sha = _read_manifest(d)
    columns = list(COLUMNS)
    if manifest_distribution(manifest) == "broad":
        columns += [n for n, _ in BROAD_FIELDS]
    files = [d / str(e.get("file", "")) for e in
             sorted(manifest["shards"], key=lambda e: e.get("shard", 0))]
    if not files:
        raise InputError("data_dir", f"{str(d)!r} lists no finished shard")
    tables = []
    for f in files:
        try:
            tables.append(pq.read_table(f, columns=columns))
        except (OSError, pa.ArrowException) as exc:
            raise InputError("data_dir", f"cannot read shard {str(f)!r} ({exc})") from None
    return pa.concat_tables(tables), manifest, sha


def _row_case(row: dict[str, Any], chief: dict[str, Any], dt_s: float
              ) -> tuple[Scenario, Plan]:
    if "dt_s" in row:  # broad: the row's own chief and dt
        chief, dt_s = broad_chief(row)
    scenario = Scenario.model_validate({
        "schema": SCENARIO_SCHEMA, "chief": {**chief,
                                             "mean_anomaly_deg": row["chief_mean_anomaly_deg"]},
        "x0_roe_m": row["x0_roe_m"], "r_koz_m": row["r_koz_m"], "beta": row["beta"],
        "dt_s": dt_s, "mission": row["mission"]})
    plan = Plan.model_validate({"schema": "intentguide.plan/1", "tf_s": row["tf_s"],
                                "b_seq": row["b_seq"], "source": "heuristic"})
    return scenario, plan


def load_training_arrays(data_dir: str | Path | Sequence[str | Path]) -> TrainingArrays:
    """Converged rows of one dataset, or of several concatenated in the order given, as
    training arrays (module docstring). InputError if a directory is not a dataset or holds
    no usable row."""
    dirs = [data_dir] if isinstance(data_dir, str | Path) else list(data_dir)
    if not dirs:
        raise InputError("data_dir", "no dataset given")
    loaded = [_load_one(d) for d in dirs]
    if len(loaded) == 1:
        return loaded[0]
    cat = {k: np.concatenate([getattr(a, k) for a in loaded])
           for k in ("x", "y", "mask", "sign", "sign_free", "reward", "index")}
    skipped: collections.Counter[str] = collections.Counter()
    for a in loaded:
        skipped.update(a.skipped)
    return TrainingArrays(**cat, rows_total=sum(a.rows_total for a in loaded),
                          rows_converged=sum(a.rows_converged for a in loaded),
                          skipped=dict(skipped), manifest_sha256=loaded[0].manifest_sha256,
                          manifest=loaded[0].manifest,
                          parts=[p for a in loaded for p in a.parts])


def _load_one(data_dir: str | Path) -> TrainingArrays:
    table, manifest, sha = read_rows(data_dir)
    fixed = manifest.get("fixed") or {}
    chief = {k: v for k, v in {**DEFAULT_CHIEF, **(fixed.get("chief") or {})}.items()
             if k != "mean_anomaly_deg"}
    dt_s = float(fixed.get("dt_s", 900.0))
    rows = table.to_pylist()
    skipped: collections.Counter[str] = collections.Counter()
    cand = [r for r in rows if r["status"] == "converged"]
    n_conv = len(cand)
    finite = [r for r in cand if r["reward"] is not None and math.isfinite(r["reward"])]
    if len(finite) < n_conv:
        skipped["no finite reward"] += n_conv - len(finite)
    x0_dom = _x0_domains(finite)
    wp_dist = _waypoint_distances(finite)
    xs, ys, masks, signs, frees, rewards, idx = [], [], [], [], [], [], []
    slot_cache: dict[tuple[Any, ...], PlanSlots] = {}
    for row, dom, dist in zip(finite, x0_dom, wp_dist, strict=True):
        try:
            scenario, plan = _row_case(row, chief, dt_s)
            slots = _cached_slots(slot_cache, scenario, plan, dom)
            if row["n_steps"] != slots.n:
                raise ValueError("n_steps differs from round(tf_s / dt)")
            if list(row["wp_domains"] or []) != list(slots.domains):
                raise ValueError("wp_domains differ from the plan's target domains")
            if not dist <= DOMAIN_TOL_M:
                raise ValueError("a waypoint lies outside its domain")
            t = encode_targets(slots, np.asarray(row["wp_roe_m"], float), row["wp_steps"],
                               check_domains=False)
        except (InputError, ValueError) as exc:  # pydantic's ValidationError is a ValueError
            skipped[_reason(exc)] += 1
            continue
        xs.append(encode_inputs(scenario, plan, slots))
        ys.append(t.y)
        masks.append(t.mask)
        signs.append(t.sign)
        frees.append(t.sign_free)
        rewards.append(row["reward"])
        idx.append(row["index"])
    if not xs:
        raise InputError("data_dir", f"{str(data_dir)!r} holds no usable converged row "
                         f"({len(rows)} rows, {n_conv} converged)")
    f32 = np.float32
    part = {"dir": str(data_dir), "manifest_sha256": sha,
            "content_hash": manifest.get("content_hash"), "config": manifest.get("config"),
            "rows": len(rows), "converged": n_conv, "used": len(xs), "skipped": dict(skipped)}
    return TrainingArrays(
        np.stack(xs).astype(f32), np.stack(ys).astype(f32), np.stack(masks).astype(f32),
        np.stack(signs).astype(f32), np.stack(frees).astype(f32),
        np.asarray(rewards, dtype=f32), np.asarray(idx, dtype=np.int64),
        rows_total=len(rows), rows_converged=n_conv, skipped=dict(skipped),
        manifest_sha256=sha, manifest=manifest, parts=[part])


def _vec6(v: Any) -> list[float]:
    return list(v) if v is not None and len(v) == 6 else [math.nan] * 6


def _row_scales(rows: list[dict[str, Any]]) -> np.ndarray:
    """The domain scale of each row (`domains.domain_scale` of its r_koz_m; 1 where it is
    missing, a malformed row that `_row_case` then skips)."""
    return np.array([1.0 if r.get("r_koz_m") is None else domain_scale(r["r_koz_m"])
                     for r in rows], float)


def _x0_domains(rows: list[dict[str, Any]]) -> list[str | None]:
    """Domain holding each row's x0 (None: none within DOMAIN_TOL_M), in one vectorised
    pass (the same test as `domains.domain_of`, at the row's domain scale s: the boxes
    scale about the origin, so the distance at s of x is s times the distance at 1 of
    x / s)."""
    if not rows:
        return []
    s = _row_scales(rows)[:, None]
    d = s * distances(np.array([_vec6(r["x0_roe_m"]) for r in rows], float) / s)  # (n, 5)
    k = np.argmin(np.where(np.isnan(d), np.inf, d), axis=1)
    best = d[np.arange(len(rows)), k]
    return [DOMAINS[int(j)] if b <= DOMAIN_TOL_M else None for j, b in zip(k, best, strict=True)]


def _waypoint_distances(rows: list[dict[str, Any]]) -> np.ndarray:
    """Largest distance [m] of each row's waypoints to the domains its wp_domains name
    (NaN for a malformed row), computed per domain in vectorised batches."""
    out = np.zeros(len(rows))
    scales = _row_scales(rows)
    groups: dict[str, tuple[list[int], list[np.ndarray]]] = {}
    for i, r in enumerate(rows):
        roe, doms = r["wp_roe_m"] or [], r["wp_domains"] or []
        if len(roe) != 6 * len(doms) or not doms or any(d not in DOMAINS for d in doms):
            out[i] = math.nan
            continue
        wp = np.asarray(roe, float).reshape(-1, 6)
        for k, d in enumerate(doms):
            g = groups.setdefault(d, ([], []))
            g[0].append(i)
            g[1].append(wp[k] / scales[i])
    for d, (ii, states) in groups.items():
        dist = scales[np.array(ii)] * distance_to_domain(np.array(states), d)  # _x0_domains
        np.maximum.at(out, np.array(ii), dist)
    return out


def _cached_slots(cache: dict[tuple[Any, ...], PlanSlots], scenario: Scenario, plan: Plan,
                  x0_domain: str | None) -> PlanSlots:
    """plan_slots, memoised on what it depends on besides t_f and x0's exact value: x0's
    domain and E/I sign, the mission, the sequence, dt and the chief's semi-major axis
    (period). N comes from t_f per row and is checked against the windows."""
    if x0_domain is None:
        return plan_slots(scenario, plan)  # raises the InputError naming x0
    scale = domain_scale(scenario.r_koz_m)
    key = (x0_domain, ei_sign(np.asarray(scenario.x0_roe_m), scale), scenario.mission,
           tuple(plan.b_seq), scenario.dt_s, scenario.chief.a_m, scale)
    if key not in cache:
        cache[key] = plan_slots(scenario, plan)
        return cache[key]
    slots = cache[key]
    n = round(plan.tf_s / scenario.dt_s)
    lo = sum(a for a, _ in slots.windows)
    hi = min(N_MAX, sum(b for _, b in slots.windows))
    if not lo <= n <= hi:
        raise ValueError(f"tf_s gives N = {n}, outside {lo} to {hi} for this sequence")
    return replace(slots, n=n)


def _reason(exc: Exception) -> str:
    """A short, countable reason (the first line, numbers dropped)."""
    text = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
    return "".join(c if not c.isdigit() else "#" for c in text)[:120]

