"""Encoding of the waypoint model's input X and output y (paper, "Waypoint generation model").

Input X (INPUT_DIM = 51 floats, version ENCODING_VERSION), in this order:

| slice | name | encoding |
|---|---|---|
| 0:6 | x0 | x0_roe_m / 100 m (qnsROE, scaled by a) |
| 6:8 | u0 | sin, cos of the chief's mean argument of latitude u0 = M0 + argp at t0 |
| 8 | ei_sign | E/I sign of x0 (`domains.ei_sign`: +1, -1, 0 on a V-bar axis) |
| 9:45 | behaviours | K_MAX = 3 slots x 12: one-hot over the 11 behaviours (Table 2) + padding |
| 45 | t_f | tf_s / (100 dt) (= N / N_MAX) |
| 46 | r_koz | r_koz_m / 40 m |
| 47 | beta | beta / 2 |
| 48:51 | mission | one-hot over circumnavigation, flyby, ducking (zeros: none given) |

A slot after the sequence's end has only its padding flag set.

Output y per behaviour slot k (padding slots are masked out of the loss):
- z = logit(p), p in (0, 1)^2 the bounded box parameters of the waypoint in its target
  domain (`domains.roe_to_domain_param`; training targets clipped to [P_CLIP, 1 - P_CLIP]
  before the logit). The waypoint is domain_param_to_roe(domain, sigmoid(z), sign): it
  lies in its target domain by construction, whatever the network outputs.
- log(d_k / N), the log share of t_f. At prediction the shares are softmax of these
  means over the valid slots, turned into integer durations in their windows summing to N
  (`durations.project_durations`).
- the E/I sign, a Bernoulli logit (target: sign = +1), used only where the sign is free:
  a passively safe target domain entered from a V-bar axis domain (c, e). Elsewhere the
  sign of x0 (or of the previous waypoint) is kept, because flipping it passes through zero
  R/N separation (the heuristic's rule, `scenario.heuristics`).
The target domain of each slot is not predicted: the plan fixes it (start domain of x0
plus the Table-2 edges, `missions.check_sequence`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ...errors import InputError
from ...scenario.admissibility import check_plan
from ...scenario.context import ScenarioContext
from ...scenario.domains import (
    DOMAIN_BOXES,
    DOMAIN_TOL_M,
    boxes,
    distance_to_domain,
    domain_param_to_roe,
    domain_scale,
    ei_sign,
    roe_to_domain_param,
)
from ...scenario.missions import N_MAX, SequenceSpec, windows_steps
from ...schemas import Plan, Scenario, Waypoints
from ...vocab import BEHAVIORS, MISSIONS
from .durations import project_durations

ENCODING_VERSION = "intentguide.waypointer-encoding/1"
K_MAX = 3
"""Most behaviours of an admissible sequence (three phases of Table 3)."""
N_BEHAVIOR_CODES = len(BEHAVIORS) + 1  # 11 behaviours + padding
X0_SCALE_M = 100.0
R_KOZ_SCALE_M = 40.0
BETA_SCALE = 2.0
P_CLIP = 0.005
"""Box parameters of training targets are clipped to [P_CLIP, 1 - P_CLIP] before the logit."""
TARGET_DIM = 3
"""Gaussian dimensions per slot: z1, z2 (logit box parameters), log share of t_f."""

INPUT_FEATURES: tuple[tuple[str, int, str], ...] = (
    ("x0", 6, "x0_roe_m / 100 m, order da, dlambda, dex, dey, dix, diy"),
    ("u0", 2, "sin, cos of the chief's mean argument of latitude M0 + argp at t0"),
    ("ei_sign", 1, "E/I sign of x0: +1, -1, or 0 on a V-bar axis (|dey + diy|/2 <= 5 m)"),
    ("behaviours", K_MAX * N_BEHAVIOR_CODES,
     f"{K_MAX} slots x one-hot over {', '.join(BEHAVIORS)}, padding"),
    ("t_f", 1, f"tf_s / ({N_MAX} dt)"),
    ("r_koz", 1, f"r_koz_m / {R_KOZ_SCALE_M:g} m"),
    ("beta", 1, f"beta / {BETA_SCALE:g}"),
    ("mission", len(MISSIONS), f"one-hot over {', '.join(MISSIONS)} (zeros: none)"),
)
INPUT_DIM = sum(w for _, w, _ in INPUT_FEATURES)
OUTPUT_FIELDS: tuple[tuple[str, str], ...] = (
    ("mean", f"(K_MAX={K_MAX}, 3): z1, z2 = logit of the box parameters, log(d_k / N)"),
    ("log_std", "(K_MAX, 3): log standard deviations of the same, softly bounded"),
    ("sign_logit", "(K_MAX,): Bernoulli logit of E/I sign +1, used where the sign is free"),
)


def feature_slices() -> dict[str, tuple[int, int]]:
    """(start, stop) of each input feature in X."""
    out, i = {}, 0
    for name, width, _ in INPUT_FEATURES:
        out[name] = (i, i + width)
        i += width
    return out


@dataclass(frozen=True)
class PlanSlots:
    """What the plan fixes for each behaviour slot of an admissible plan.

    domains: target domain of each behaviour; windows: its duration window [steps];
    sign_free: whether the E/I sign of its waypoint is a free choice; n: N = round(tf/dt);
    scale: the scenario's domain scale (`domains.domain_scale` of r_koz), the boxes the
    box parameters p refer to.
    """

    spec: SequenceSpec
    domains: tuple[str, ...]
    windows: tuple[tuple[int, int], ...]
    sign_free: tuple[bool, ...]
    n: int
    x0_sign: int
    scale: float = 1.0

    @property
    def k(self) -> int:
        return len(self.domains)


def plan_slots(scenario: Scenario, plan: Plan) -> PlanSlots:
    """PlanSlots of an admissible plan (InputError from `check_plan` otherwise)."""
    spec = check_plan(scenario, plan)
    if len(spec.b_seq) > K_MAX:  # cannot happen for Table 3 (three phases)
        raise InputError("plan.b_seq", f"has {len(spec.b_seq)} behaviours, the waypoint "
                         f"model takes at most {K_MAX}")
    dt = scenario.dt_s
    windows = tuple(windows_steps(spec, ScenarioContext.of(scenario).period_s, dt))
    free = tuple((not DOMAIN_BOXES[spec.domains[k]].safe) and DOMAIN_BOXES[d].safe
                 for k, d in enumerate(spec.domains[1:]))
    scale = domain_scale(scenario.r_koz_m)
    return PlanSlots(spec, tuple(spec.domains[1:]), windows, free, round(plan.tf_s / dt),
                     ei_sign(np.asarray(scenario.x0_roe_m), scale), scale)


def encode_inputs(scenario: Scenario, plan: Plan, slots: PlanSlots | None = None
                  ) -> np.ndarray:
    """X (INPUT_DIM,) float32 of an admissible plan (module docstring)."""
    slots = plan_slots(scenario, plan) if slots is None else slots
    c = scenario.chief
    u0 = math.radians(c.mean_anomaly_deg + c.argp_deg)
    beh = np.zeros((K_MAX, N_BEHAVIOR_CODES))
    for k in range(K_MAX):
        if k < slots.k:
            beh[k, BEHAVIORS.index(slots.spec.b_seq[k])] = 1.0
        else:
            beh[k, -1] = 1.0
    mission = np.zeros(len(MISSIONS))
    if scenario.mission is not None:
        mission[MISSIONS.index(scenario.mission)] = 1.0
    x = np.concatenate([
        np.asarray(scenario.x0_roe_m, float) / X0_SCALE_M,
        [math.sin(u0), math.cos(u0)], [float(slots.x0_sign)], beh.ravel(),
        [plan.tf_s / (N_MAX * scenario.dt_s)], [scenario.r_koz_m / R_KOZ_SCALE_M],
        [scenario.beta / BETA_SCALE], mission])
    assert x.shape == (INPUT_DIM,)
    return x.astype(np.float32)


def _logit(p: np.ndarray) -> np.ndarray:
    return np.log(p) - np.log1p(-p)


def _sigmoid(z: np.ndarray) -> np.ndarray:
    return 0.5 * (1.0 + np.tanh(0.5 * np.asarray(z, float)))  # overflow-free


@dataclass(frozen=True)
class SlotTargets:
    """Training targets of one sample, padded to K_MAX slots."""

    y: np.ndarray          # (K_MAX, TARGET_DIM) float32
    mask: np.ndarray       # (K_MAX,) float32, 1 for a behaviour slot
    sign: np.ndarray       # (K_MAX,) float32, 1 for E/I sign +1
    sign_free: np.ndarray  # (K_MAX,) float32, 1 where the sign is a free choice


def encode_targets(slots: PlanSlots, wp_roe_m: np.ndarray, wp_steps: Sequence[int],
                   tol_m: float = DOMAIN_TOL_M, check_domains: bool = True) -> SlotTargets:
    """Targets of waypoints (K, 6) with steps (K,) for the plan's slots.

    ValueError naming the inconsistency when the waypoints do not fit the plan: wrong
    count, a waypoint outside its target domain (skipped with check_domains=False, for a
    caller that checked it in bulk), steps outside a window or not summing to N, or an E/I
    sign flipped where the plan keeps it.
    """
    wp = np.asarray(wp_roe_m, float).reshape(-1, 6)
    steps = [int(s) for s in wp_steps]
    K = slots.k
    if wp.shape[0] != K or len(steps) != K:
        raise ValueError(f"expected {K} waypoints and steps, got {wp.shape[0]} and "
                         f"{len(steps)}")
    if sum(steps) != slots.n:
        raise ValueError(f"steps sum to {sum(steps)}, expected N = {slots.n}")
    y = np.zeros((K_MAX, TARGET_DIM))
    mask, sign_t, free = np.zeros(K_MAX), np.zeros(K_MAX), np.zeros(K_MAX)
    carried = slots.x0_sign
    for k, dom in enumerate(slots.domains):
        if check_domains and float(distance_to_domain(wp[k], dom, slots.scale)) > tol_m:
            raise ValueError(f"waypoint {k} lies outside its domain {dom!r}")
        lo, hi = slots.windows[k]
        if not lo <= steps[k] <= hi:
            raise ValueError(f"steps[{k}] = {steps[k]} outside the window [{lo}, {hi}]")
        p, s = roe_to_domain_param(dom, wp[k], slots.scale)
        if DOMAIN_BOXES[dom].safe:
            if not slots.sign_free[k] and int(s) != carried:
                raise ValueError(f"waypoint {k} flips the E/I sign where the plan keeps it")
            carried = int(s)
        y[k, :2] = _logit(np.clip(p, P_CLIP, 1.0 - P_CLIP))
        y[k, 2] = math.log(steps[k] / slots.n)
        mask[k] = 1.0
        sign_t[k] = 1.0 if int(s) > 0 else 0.0
        free[k] = float(slots.sign_free[k])
    f32 = np.float32
    return SlotTargets(y.astype(f32), mask.astype(f32), sign_t.astype(f32), free.astype(f32))


def decode(slots: PlanSlots, mean: np.ndarray, sign_logit: np.ndarray,
           dt_s: float) -> Waypoints:
    """Waypoints from the network's mean (K_MAX, 3) and sign logits (K_MAX,).

    Each waypoint is domain_param_to_roe(domain, sigmoid(z), sign), inside its target
    domain by construction (np.clip guards float round-off only); durations by
    `project_durations` of the softmax shares over the valid slots.
    """
    mean = np.asarray(mean, float)
    logits = np.asarray(sign_logit, float)
    K = slots.k
    ls = mean[:K, 2]
    shares = np.exp(ls - ls.max())
    steps = project_durations(shares / shares.sum(), slots.windows, slots.n)
    carried = slots.x0_sign if slots.x0_sign != 0 else 1
    wps: list[dict[str, Any]] = []
    for k, dom in enumerate(slots.domains):
        box = boxes(slots.scale)[dom]
        if box.safe:
            if slots.sign_free[k]:
                carried = 1 if logits[k] >= 0.0 else -1
            sign = carried
        else:
            sign = 1
        p = np.clip(_sigmoid(mean[k, :2]), 0.0, 1.0)
        roe = domain_param_to_roe(dom, p, sign, slots.scale)
        roe[1] = np.clip(roe[1], *box.dlambda_m)
        v = np.clip(roe[3], *box.v_range(sign))
        roe[3] = roe[5] = v
        wps.append({"behavior": slots.spec.b_seq[k], "domain": dom,
                    "roe_m": [float(x) for x in roe], "steps": steps[k]})
    return Waypoints.model_validate({"schema": "intentguide.waypoints/1", "dt_s": dt_s,
                                     "waypoints": wps, "source": "neural"})
