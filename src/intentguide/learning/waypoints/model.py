"""The conditional Gaussian MLP and its losses (paper, "Waypoint generation model";
supplement, "Training").

p_theta(y | X) is a diagonal Gaussian over the TARGET_DIM = 3 numbers of each behaviour
slot (`encoding`), times a Bernoulli over the E/I sign where the sign is free. The MLP
maps X to, per slot, the mean (3), the log standard deviation (3) and the sign logit (1).
The log-std is bounded softly: log_std = lo + (hi - lo) sigmoid(raw), so it stays in
[lo, hi] (default [-5, 2]) with a gradient everywhere.

Losses, per sample i: nll_i = -log p_theta(y_i | X_i), summed over the valid slots and
dimensions (plus the sign's binary cross-entropy where it is free).
- unweighted: mean_i nll_i over the batch;
- weighted (supplement eq. for L(theta)): sum_i w_i nll_i with
  w_i = (R_i - R_min) / sum_j (R_j - R_min), R_min the batch's smallest reward. When all
  rewards of a batch are equal the formula is 0/0; the weights then fall back to uniform,
  1/B (the limit of the formula for rewards shifted by any common epsilon).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
from torch import nn

from .encoding import INPUT_DIM, K_MAX, TARGET_DIM

OUT_PER_SLOT = 2 * TARGET_DIM + 1
_HALF_LOG_2PI = 0.5 * math.log(2.0 * math.pi)


@dataclass
class GaussianOutput:
    mean: torch.Tensor        # (B, K_MAX, TARGET_DIM)
    log_std: torch.Tensor     # (B, K_MAX, TARGET_DIM)
    sign_logit: torch.Tensor  # (B, K_MAX)


class WaypointMLP(nn.Module):
    """X (B, INPUT_DIM) -> GaussianOutput; `layers` hidden layers of width `hidden`, SiLU."""

    def __init__(self, hidden: int = 256, layers: int = 3, log_std_min: float = -5.0,
                 log_std_max: float = 2.0, input_dim: int = INPUT_DIM,
                 k_max: int = K_MAX) -> None:
        super().__init__()
        mods: list[nn.Module] = []
        d = input_dim
        for _ in range(layers):
            mods += [nn.Linear(d, hidden), nn.SiLU()]
            d = hidden
        self.body = nn.Sequential(*mods)
        self.head = nn.Linear(d, k_max * OUT_PER_SLOT)
        self.k_max = k_max
        self.log_std_min = float(log_std_min)
        self.log_std_max = float(log_std_max)

    def forward(self, x: torch.Tensor) -> GaussianOutput:
        out = self.head(self.body(x)).view(-1, self.k_max, OUT_PER_SLOT)
        mean = out[..., :TARGET_DIM]
        span = self.log_std_max - self.log_std_min
        log_std = self.log_std_min + span * torch.sigmoid(out[..., TARGET_DIM:2 * TARGET_DIM])
        return GaussianOutput(mean, log_std, out[..., -1])


def sample_nll(out: GaussianOutput, y: torch.Tensor, mask: torch.Tensor,
               sign: torch.Tensor, sign_free: torch.Tensor) -> torch.Tensor:
    """-log p_theta(y_i | X_i) per sample (B,): Gaussian over valid slots and dimensions,
    plus the Bernoulli of the sign where it is free."""
    z = (y - out.mean) * torch.exp(-out.log_std)
    gauss = (0.5 * z * z + out.log_std + _HALF_LOG_2PI).sum(-1)           # (B, K)
    bce = nn.functional.binary_cross_entropy_with_logits(out.sign_logit, sign,
                                                         reduction="none")  # (B, K)
    return (gauss * mask + bce * sign_free).sum(-1)


def reward_weights(reward: torch.Tensor) -> torch.Tensor:
    """w_i = (R_i - R_min) / sum_j (R_j - R_min) over the batch; uniform 1/B if all equal."""
    shifted = reward - reward.min()
    total = shifted.sum()
    if not bool(total > 0):
        return torch.full_like(reward, 1.0 / reward.numel())
    return shifted / total


def batch_loss(nll: torch.Tensor, reward: torch.Tensor | None) -> torch.Tensor:
    """The training loss of a batch: sum_i w_i nll_i (weighted, rewards given) or the mean
    of nll_i (unweighted, reward None)."""
    if reward is None:
        return nll.mean()
    return (reward_weights(reward) * nll).sum()


def count_parameters(model: nn.Module) -> int:
    return sum(p.numel() for p in model.parameters())
