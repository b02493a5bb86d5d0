"""The same convex subproblem as problem.ConvexSubproblem, modelled with cvxpy + Clarabel.

Two modes, same interface (set_safety / set_trust / set_weight / solve):
- "dpp": built once with cvxpy Parameters (disciplined parametrized programming), so
  cvxpy caches the canonicalisation and only refills data each SCP iteration;
- "rebuild": the cvxpy Problem is rebuilt every iteration (the common anti-pattern), used
  as the benchmark baseline.
"""

from __future__ import annotations

import time
import warnings
from typing import Any

import cvxpy as cp
import numpy as np
import scipy.sparse as sp

from .problem import U_SCALE, ConicSolution


class CvxpySubproblem:
    def __init__(self, phi: np.ndarray, gamma: np.ndarray, x0: np.ndarray,
                 wp_nodes: list[int], wp_states: np.ndarray, k_rows: int, safety: bool = True,
                 mode: str = "dpp", solver_opts: dict | None = None) -> None:
        if mode not in ("dpp", "rebuild"):
            raise ValueError(mode)
        self.mode = mode
        self.solver_opts = dict(solver_opts or {})
        N = phi.shape[0]
        self.N, self.K, self.safety = N, (k_rows if safety else 0), safety
        self.x0 = np.asarray(x0, float)
        J = N + 1
        # dynamics as sparse matrices on vec(X) (x_1..x_N, C order) and vec(U~)
        PG = np.einsum("jab,jbc->jac", phi, gamma[:N]) * U_SCALE
        blocks: list[list[sp.spmatrix | None]] = [[None] * N for _ in range(N)]
        for j in range(N):
            blocks[j][j] = sp.eye(6)
            if j >= 1:
                blocks[j][j - 1] = sp.csr_matrix(-phi[j])
        self.A_dyn = sp.bmat(blocks, format="csr")
        self.B_dyn = sp.block_diag([PG[j] for j in range(N)], format="csr")
        self.b_dyn = np.zeros(6 * N)
        self.b_dyn[:6] = phi[0] @ self.x0
        self.wp_nodes = list(wp_nodes)
        self.wp_states = np.asarray(wp_states, float)
        # data that changes per iteration
        self.ax = np.zeros((J * max(self.K, 1), 6))
        self.au = np.zeros((J * max(self.K, 1), 3))
        self.rhs = np.zeros(J * max(self.K, 1))
        self.xbar = np.zeros((N, 6))
        self.r = 1.0
        self.w = 10.0
        self._rep = np.repeat(np.arange(J), max(self.K, 1))
        self._prob: cp.Problem | None = None
        if mode == "dpp":
            self._build(params=True)

    def _build(self, params: bool) -> None:
        N, J = self.N, self.N + 1
        X = cp.Variable((N, 6))
        U = cp.Variable((N, 3))
        S = cp.Variable(N)
        cons = [self.A_dyn @ cp.vec(X, order="C") - self.B_dyn @ cp.vec(U, order="C")
                == self.b_dyn]
        for jk, wk in zip(self.wp_nodes, self.wp_states, strict=True):
            cons.append(X[jk - 1] == wk)
        cons.append(cp.norm(U, 2, axis=1) <= S)
        obj = U_SCALE * cp.sum(S)
        self._vars: tuple[Any, ...] = (X, U, S, None)
        if self.safety:
            Nu = cp.Variable(J)
            mk: Any = (lambda shape, v: cp.Parameter(shape, value=v)) if params else (
                lambda shape, v: v)
            self._p_ax = mk(self.ax.shape, self.ax)
            self._p_au = mk(self.au.shape, self.au * U_SCALE)
            self._p_rhs = mk(self.rhs.shape, self.rhs)
            self._p_xbar = mk(self.xbar.shape, self.xbar)
            self._p_r: Any = mk((), self.r) if params else self.r
            self._p_w: Any = cp.Parameter(nonneg=True, value=self.w) if params else self.w
            Xf = cp.vstack([np.zeros((1, 6)), X])        # x_0 term is in rhs
            Uf = cp.vstack([U, np.zeros((1, 3))])
            rows = (cp.sum(cp.multiply(self._p_ax, Xf[self._rep]), axis=1)
                    + cp.sum(cp.multiply(self._p_au, Uf[self._rep]), axis=1) - Nu[self._rep])
            cons += [rows <= self._p_rhs, Nu >= 0, cp.abs(X - self._p_xbar) <= self._p_r]
            obj = obj + self._p_w * cp.sum(Nu)
            self._vars = (X, U, S, Nu)
        self._prob = cp.Problem(cp.Minimize(obj), cons)

    def set_safety(self, a_x: np.ndarray, a_u: np.ndarray, rhs: np.ndarray) -> None:
        ax = a_x.copy()
        ax[0] = 0.0                                 # x_0 is data (its term is in rhs)
        au = a_u.copy()
        au[-1] = 0.0                                # no impulse at the final node
        self.ax, self.au, self.rhs = ax.reshape(-1, 6), au.reshape(-1, 3), rhs.ravel()

    def set_trust(self, xbar: np.ndarray, radius_m: float) -> None:
        self.xbar, self.r = xbar[1:].copy(), float(radius_m)

    def set_weight(self, w: float) -> None:
        self.w = float(w)

    def solve(self) -> ConicSolution:
        t0 = time.perf_counter()
        if self.mode == "rebuild" or self._prob is None:
            self._build(params=False)
        elif self.safety:
            self._p_ax.value, self._p_au.value = self.ax, self.au * U_SCALE
            self._p_rhs.value, self._p_xbar.value = self.rhs, self.xbar
            self._p_r.value, self._p_w.value = self.r, self.w
        assert self._prob is not None
        try:
            with warnings.catch_warnings():   # OPTIMAL_INACCURATE is a status we handle
                warnings.filterwarnings("ignore", message="Solution may be inaccurate")
                self._prob.solve(solver=cp.CLARABEL, **self.solver_opts)
            status = self._prob.status
        except cp.error.SolverError as exc:
            status = f"solver_error: {exc}"
        X, U, S, Nu = self._vars
        ok = status in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE)
        N = self.N
        x = np.vstack([self.x0, X.value if ok else np.zeros((N, 6))])
        u = (U.value * U_SCALE) if ok else np.zeros((N, 3))
        nu = np.maximum(Nu.value, 0.0) if (ok and Nu is not None) else np.zeros(N + 1)
        it = int(self._prob.solver_stats.num_iters or 0) if ok else 0
        return ConicSolution(ok, "Solved" if ok else str(status), x, u, nu,
                             float(self._prob.value) if ok else np.inf, it,
                             time.perf_counter() - t0)
