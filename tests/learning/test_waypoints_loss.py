"""The waypoint model's losses against the supplement's formula on hand-made batches."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from intentguide.learning.waypoints.encoding import INPUT_DIM, K_MAX, TARGET_DIM
from intentguide.learning.waypoints.model import (
    GaussianOutput,
    WaypointMLP,
    batch_loss,
    count_parameters,
    reward_weights,
    sample_nll,
)


def test_reward_weights_formula():
    r = torch.tensor([-10.0, -4.0, -7.0, -1.0])
    w = reward_weights(r)
    # w_i = (R_i - R_min) / sum_j (R_j - R_min): shifted (0, 6, 3, 9), sum 18
    torch.testing.assert_close(w, torch.tensor([0.0, 6 / 18, 3 / 18, 9 / 18]))
    assert float(w.sum()) == pytest.approx(1.0)


def test_reward_weights_all_equal_fall_back_to_uniform():
    torch.testing.assert_close(reward_weights(torch.full((4,), -3.0)), torch.full((4,), 0.25))
    torch.testing.assert_close(reward_weights(torch.tensor([2.0])), torch.tensor([1.0]))


def _hand_batch():
    """Three samples, K_MAX slots: sample 0 has 1 slot, 1 has 2, 2 has 3; sign free on a few."""
    g = torch.Generator().manual_seed(3)
    B = 3
    out = GaussianOutput(mean=torch.randn(B, K_MAX, TARGET_DIM, generator=g),
                         log_std=0.3 * torch.randn(B, K_MAX, TARGET_DIM, generator=g),
                         sign_logit=torch.randn(B, K_MAX, generator=g))
    y = torch.randn(B, K_MAX, TARGET_DIM, generator=g)
    mask = torch.tensor([[1.0, 0, 0], [1, 1, 0], [1, 1, 1]])
    sign = torch.tensor([[1.0, 0, 0], [0, 1, 0], [1, 0, 1]])
    free = torch.tensor([[1.0, 0, 0], [0, 0, 0], [0, 1, 1]])
    return out, y, mask, sign, free


def _manual_log_p(out, y, mask, sign, free, i):
    """log p(y_i | X_i) written out from the Gaussian and Bernoulli densities."""
    total = 0.0
    for k in range(K_MAX):
        if mask[i, k]:
            for d in range(TARGET_DIM):
                mu, ls = float(out.mean[i, k, d]), float(out.log_std[i, k, d])
                s = math.exp(ls)
                z = (float(y[i, k, d]) - mu) / s
                total += -0.5 * z * z - ls - 0.5 * math.log(2 * math.pi)
        if free[i, k]:
            p = 1.0 / (1.0 + math.exp(-float(out.sign_logit[i, k])))
            total += math.log(p) if sign[i, k] == 1 else math.log(1 - p)
    return total


def test_nll_is_minus_log_density():
    out, y, mask, sign, free = _hand_batch()
    nll = sample_nll(out, y, mask, sign, free)
    for i in range(3):
        assert float(nll[i]) == pytest.approx(-_manual_log_p(out, y, mask, sign, free, i),
                                              rel=1e-5)


def test_weighted_loss_equals_supplement_formula():
    out, y, mask, sign, free = _hand_batch()
    rewards = [-20.0, -5.0, -11.0]
    r_min = min(rewards)
    w = [(r - r_min) / sum(rj - r_min for rj in rewards) for r in rewards]
    expect = -sum(w[i] * _manual_log_p(out, y, mask, sign, free, i) for i in range(3))
    got = batch_loss(sample_nll(out, y, mask, sign, free), torch.tensor(rewards))
    assert float(got) == pytest.approx(expect, rel=1e-5)
    unweighted = -np.mean([_manual_log_p(out, y, mask, sign, free, i) for i in range(3)])
    assert float(batch_loss(sample_nll(out, y, mask, sign, free), None)) == pytest.approx(
        unweighted, rel=1e-5)


def test_mlp_shapes_and_bounded_log_std():
    torch.manual_seed(0)
    m = WaypointMLP(hidden=256, layers=3)
    assert 150_000 < count_parameters(m) < 250_000  # about 0.2 M parameters
    with torch.no_grad():
        out = m(1e3 * torch.randn(7, INPUT_DIM))
    assert out.mean.shape == (7, K_MAX, TARGET_DIM) and out.sign_logit.shape == (7, K_MAX)
    assert float(out.log_std.min()) >= -5.0 and float(out.log_std.max()) <= 2.0
