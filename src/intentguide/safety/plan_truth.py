"""The nonlinear truth of one planned trajectory's free drifts, computed once for all of its
checks: `scp.verify` (the drift from every node's post-impulse state, the open loop from
x_0) and `safety.report` (the drift after each burn, from the final node and with each burn
missed, and the osculating starts of its truth Monte Carlo).

`PlanTruth` maps every start it may be asked for (the post-impulse state of every node,
x_N at the last, and the pre-impulse state of every node with an impulse and of node 0)
mean -> osculating in one `astro.truth.mean_to_osculating` run, and integrates all of them
once (`astro.truth.propagate_pairs`) over the union of the drift grids its users declare.
A user asks with its own epochs and mean qnsROE states (`osculating`, `drift_rtn`); a start
or a grid it does not hold is computed on the spot, as without it, so the answer never
depends on what was shared. The results equal the unshared ones up to the integrator's
batch effects (the step grid follows the shortest chief period of the batch; the averaging
window of the map the longest window): a few 1e-6 m (tests/safety/test_plan_truth.py).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..astro.elements import KeplerElements
from ..astro.roe import eci_to_rtn_relative
from ..astro.stm import control_matrix
from ..astro.truth import osculating_pairs, propagate_pairs

MATCH_TOL_M = 1e-9
"""A state asked for is the held one when every qnsROE component agrees within this [m]
(the same arithmetic in another array layout can differ in the last bits)."""


def post_impulse(chief: KeplerElements, t_s: np.ndarray, x: np.ndarray, u: np.ndarray
                 ) -> np.ndarray:
    """Post-impulse states x_j + Gamma_j u_j (J, 6) of nodes t_s (J,), x_N at the last."""
    gam = control_matrix(chief, t_s)
    post = np.array(x, float)
    post[:-1] += np.einsum("jab,jb->ja", gam[:-1], u)
    return post


class PlanTruth:
    """Shared truth starts and drifts of one trajectory (module docstring): the chief's
    mean elements, node epochs t_s (J,), pre-impulse qnsROE x (J, 6) [m], impulses u
    (J - 1, 3) [m/s]; taus: the drift grids [s] (each increasing from 0) its users will
    ask for."""

    def __init__(self, chief: KeplerElements, t_s: np.ndarray, x: np.ndarray, u: np.ndarray,
                 taus: Sequence[np.ndarray] = ()) -> None:
        t = np.asarray(t_s, float)
        x = np.asarray(x, float)
        u = np.asarray(u, float).reshape(-1, 3)
        pre = np.union1d([0], np.flatnonzero(np.linalg.norm(u, axis=1) > 0.0)).astype(int)
        self.chief = chief
        self.t_nodes = np.concatenate([t, t[pre]])
        self.states = np.concatenate([post_impulse(chief, t, x, u), x[pre]])
        self.chief_eci, self.deputy_eci = osculating_pairs(chief, self.t_nodes, self.states)
        self._by_epoch: dict[float, list[int]] = {}
        for row, epoch in enumerate(self.t_nodes):
            self._by_epoch.setdefault(float(epoch), []).append(row)
        self.tau_s = np.unique(np.concatenate([np.asarray(g, float) for g in taus])) \
            if taus else np.zeros(0)
        if self.tau_s.size > 1:
            c, d = propagate_pairs(self.chief_eci, self.deputy_eci,
                                   np.arange(self.states.shape[0]), self.tau_s)
            self.rtn_m = np.swapaxes(eci_to_rtn_relative(c, d)[0], 0, 1)   # (rows, T, 3)
        else:
            self.rtn_m = np.zeros((self.states.shape[0], self.tau_s.size, 3))

    def _rows(self, chief: KeplerElements, t_s: np.ndarray, states: np.ndarray
              ) -> np.ndarray | None:
        """Held rows of the starts (epochs t_s (k,), mean qnsROE states (k, 6)), or None
        when one of them is not held (or the chief differs)."""
        if chief != self.chief:
            return None
        rows = np.empty(len(t_s), int)
        for i, (epoch, state) in enumerate(zip(np.asarray(t_s, float), states, strict=True)):
            hit = [r for r in self._by_epoch.get(float(epoch), ())
                   if np.max(np.abs(self.states[r] - state)) <= MATCH_TOL_M]
            if not hit:
                return None
            rows[i] = hit[0]
        return rows

    def osculating(self, chief: KeplerElements, t_s: np.ndarray, states: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray]:
        """`astro.truth.osculating_pairs(chief, t_s, states)`, from the held starts when
        every one is held."""
        rows = self._rows(chief, t_s, np.asarray(states, float))
        if rows is None:
            return osculating_pairs(chief, np.asarray(t_s, float), np.asarray(states, float))
        return self.chief_eci[rows], self.deputy_eci[rows]

    def drift_rtn(self, chief: KeplerElements, t_s: np.ndarray, states: np.ndarray,
                  tau_s: np.ndarray) -> np.ndarray:
        """Truth RTN positions (k, T, 3) [m] of the free drifts from the starts (epochs
        t_s (k,), mean qnsROE states (k, 6)) at drift offsets tau_s (T,): held arcs when
        every start and every offset is held, else integrated here."""
        tau = np.asarray(tau_s, float)
        rows = self._rows(chief, t_s, np.asarray(states, float))
        idx = np.searchsorted(self.tau_s, tau)
        held = (rows is not None and idx.size > 0 and idx[-1] < self.tau_s.size
                and np.array_equal(self.tau_s[np.minimum(idx, self.tau_s.size - 1)], tau))
        if held:
            assert rows is not None
            return self.rtn_m[rows][:, idx]
        c_eci, d_eci = self.osculating(chief, t_s, states)
        c, d = propagate_pairs(c_eci, d_eci, np.arange(c_eci.shape[0]), tau)
        return np.swapaxes(eci_to_rtn_relative(c, d)[0], 0, 1)


def drift_rtn(chief: KeplerElements, t_s: np.ndarray, states: np.ndarray, tau_s: np.ndarray,
              shared: PlanTruth | None = None) -> np.ndarray:
    """Truth RTN positions (k, T, 3) of free drifts from mean qnsROE starts (k, 6) at
    epochs t_s (k,), sampled at drift offsets tau_s (T,): from `shared` when given."""
    if shared is not None:
        return shared.drift_rtn(chief, t_s, states, tau_s)
    c_eci, d_eci = osculating_pairs(chief, np.asarray(t_s, float), np.asarray(states, float))
    c, d = propagate_pairs(c_eci, d_eci, np.arange(c_eci.shape[0]), np.asarray(tau_s, float))
    return np.swapaxes(eci_to_rtn_relative(c, d)[0], 0, 1)
