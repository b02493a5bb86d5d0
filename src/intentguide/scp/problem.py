"""The convex subproblem as a direct sparse conic program for Clarabel, built once per shape.

Variables z = [x_1..x_N (6N) | u~_0..u~_{N-1} (3N) | s_0..s_{N-1} (N) | nu_0..nu_N (N+1)],
u = U_SCALE * u~ (mm/s internally, for conditioning). Rows (Clarabel: A z + s = b, s in K):
  zero cone   x_{j+1} - Phi_j x_j - Phi_j Gamma_j u_j = 0      (paper eq. 1b; x_0 fixed)
              x_{j_k} = w_k                                   (eq. 1c)
  nonneg      a_x . x_j + a_u . u_j - nu_j <= a_x . xbar_j + a_u . ubar_j - cbar   (linearised eq. 1d)
              nu >= 0
              |x_j - xbar_j|_inf <= r                          (trust region, metres)
  SOC(4)      ||u_j|| <= s_j
Objective: U_SCALE * sum s_j + w * sum nu_j. Only values of A, b and q change between SCP
iterations; the sparsity pattern is fixed, so Clarabel's data update is used.
"""

from __future__ import annotations

from dataclasses import dataclass

import clarabel
import numpy as np
import scipy.sparse as sp

U_SCALE = 1e-3  # impulse variable unit [m/s]


@dataclass
class ConicSolution:
    ok: bool
    status: str
    x: np.ndarray        # (N+1, 6) including x_0
    u: np.ndarray        # (N, 3) [m/s]
    nu: np.ndarray       # (N+1,)
    objective: float     # model objective (fuel + w * sum nu)
    iterations: int
    solve_s: float


class ConvexSubproblem:
    """Sparse conic program of one shape (N, waypoint nodes, K safety rows per node)."""

    def __init__(self, phi: np.ndarray, gamma: np.ndarray, x0: np.ndarray,
                 wp_nodes: list[int], wp_states: np.ndarray, k_rows: int, safety: bool = True,
                 settings: dict | None = None) -> None:
        N = gamma.shape[0] - 1 if gamma.shape[0] == phi.shape[0] + 1 else phi.shape[0]
        self.N, self.K, self.safety = N, (k_rows if safety else 0), safety
        J = N + 1
        nx, nu_, ns, nn = 6 * N, 3 * N, N, (J if safety else 0)
        self.ox, self.ou, self.os, self.on = 0, nx, nx + nu_, nx + nu_ + ns
        self.nvar = nx + nu_ + ns + nn
        self.x0 = np.asarray(x0, float)
        rows, cols, vals, b = [], [], [], []
        r = 0

        def add(rr, cc, vv):
            rows.append(np.asarray(rr).ravel())
            cols.append(np.asarray(cc).ravel())
            vals.append(np.asarray(vv, float).ravel())

        ix = lambda j: self.ox + 6 * (j - 1)  # noqa: E731  (x_j, j >= 1)
        iu = lambda j: self.ou + 3 * j  # noqa: E731
        a6 = np.arange(6)
        a3 = np.arange(3)
        # dynamics
        PG = np.einsum("jab,jbc->jac", phi[:N], gamma[:N]) * U_SCALE
        for j in range(N):
            rr = r + a6
            add(rr, ix(j + 1) + a6, np.ones(6))
            if j >= 1:
                add(np.repeat(rr, 6), np.tile(ix(j) + a6, 6), -phi[j])
            add(np.repeat(rr, 3), np.tile(iu(j) + a3, 6), -PG[j])
            b.append(phi[0] @ self.x0 if j == 0 else np.zeros(6))
            r += 6
        for jk, wk in zip(wp_nodes, wp_states, strict=True):
            add(r + a6, ix(jk) + a6, np.ones(6))
            b.append(np.asarray(wk, float))
            r += 6
        self.n_zero = r
        # safety rows
        self.safety_val_slices: list[tuple[int, int]] = []
        nnz_before = sum(v.size for v in vals)
        self.r_safety = r
        if safety:
            self._saf_x_pos, self._saf_u_pos = [], []
            for j in range(J):
                for _k in range(self.K):
                    if j >= 1:
                        add(np.full(6, r), ix(j) + a6, np.ones(6))
                    if j < N:
                        add(np.full(3, r), iu(j) + a3, np.ones(3))
                    add([r], [self.on + j], [-1.0])
                    r += 1
            b.append(np.zeros(J * self.K))
            add(r + np.arange(J), self.on + np.arange(J), -np.ones(J))  # nu >= 0
            b.append(np.zeros(J))
            r += J
            self.r_trust = r
            add(r + np.arange(nx), self.ox + np.arange(nx), np.ones(nx))
            add(r + nx + np.arange(nx), self.ox + np.arange(nx), -np.ones(nx))
            b.append(np.zeros(2 * nx))
            r += 2 * nx
        self.n_nonneg = r - self.n_zero
        nnz_safety_end = sum(v.size for v in vals)
        # second-order cones
        self.r_soc = r
        for j in range(N):
            add([r], [self.os + j], [-1.0])
            add(r + 1 + a3, iu(j) + a3, -np.ones(3))
            r += 4
        b.append(np.zeros(4 * N))
        self.m = r
        R, C, V = np.concatenate(rows), np.concatenate(cols), np.concatenate(vals)
        # permutation from our value order to CSC data order (values never dropped)
        tag = sp.csc_matrix((np.arange(1, V.size + 1, dtype=float), (R, C)), shape=(r, self.nvar))
        self._perm = tag.data.astype(np.int64) - 1
        self._indices, self._indptr = tag.indices.copy(), tag.indptr.copy()
        self._vals = V
        self._saf_slice = slice(nnz_before, nnz_safety_end)
        self.b = np.concatenate(b)
        self.q = np.zeros(self.nvar)
        self.q[self.os:self.os + ns] = U_SCALE
        if safety:
            self.q[self.on:] = 10.0
        self.cones = [clarabel.ZeroConeT(self.n_zero)]
        if self.n_nonneg:
            self.cones.append(clarabel.NonnegativeConeT(self.n_nonneg))
        self.cones += [clarabel.SecondOrderConeT(4) for _ in range(N)]
        st = clarabel.DefaultSettings()
        st.verbose = False
        st.presolve_enable = False
        st.input_sparse_dropzeros = False
        for k, v in (settings or {}).items():
            setattr(st, k, v)
        self._settings = st
        self._solver: clarabel.DefaultSolver | None = None
        self.P = sp.csc_matrix((self.nvar, self.nvar))
        if safety:  # positions of the safety coefficients within self._vals
            sv = np.arange(self._saf_slice.start, self._saf_slice.stop)
            self._saf_positions = sv[: sv.size - J - 2 * nx]  # the linearised rows only
        self._wp_nodes = list(wp_nodes)

    # --- data updates ------------------------------------------------------------------
    def _A(self) -> sp.csc_matrix:
        return sp.csc_matrix((self._vals[self._perm], self._indices, self._indptr),
                             shape=(self.m, self.nvar))

    def set_safety(self, a_x: np.ndarray, a_u: np.ndarray, rhs: np.ndarray) -> None:
        """Rows a_x (J, K, 6) . x_j + a_u (J, K, 3) . u_j - nu_j <= rhs (J, K); u in m/s."""
        N, J, K = self.N, self.N + 1, self.K
        parts = []
        for j in range(J):  # same order as in __init__
            blk = []
            if j >= 1:
                blk.append(a_x[j])
            if j < N:
                blk.append(a_u[j] * U_SCALE)
            blk.append(-np.ones((K, 1)))
            parts.append(np.concatenate(blk, axis=1).ravel())
        self._vals[self._saf_positions] = np.concatenate(parts)
        self.b[self.r_safety:self.r_safety + J * K] = rhs.ravel()

    def set_trust(self, xbar: np.ndarray, radius_m: float) -> None:
        nx = 6 * self.N
        flat = xbar[1:].ravel()
        self.b[self.r_trust:self.r_trust + nx] = radius_m + flat
        self.b[self.r_trust + nx:self.r_trust + 2 * nx] = radius_m - flat

    def set_weight(self, w: float) -> None:
        self.q[self.on:] = w

    def solve(self) -> ConicSolution:
        if self._solver is None:
            self._solver = clarabel.DefaultSolver(self.P, self.q, self._A(), self.b, self.cones,
                                                  self._settings)
        else:
            self._solver.update(q=self.q, b=self.b, A=self._vals[self._perm])
        sol = self._solver.solve()
        status = str(sol.status)
        ok = status in ("Solved", "AlmostSolved")
        z = np.asarray(sol.x)
        N = self.N
        x = np.vstack([self.x0, z[self.ox:self.ox + 6 * N].reshape(N, 6)])
        u = z[self.ou:self.ou + 3 * N].reshape(N, 3) * U_SCALE
        nu = z[self.on:self.on + N + 1] if self.safety else np.zeros(N + 1)
        return ConicSolution(ok, status, x, u, np.maximum(nu, 0.0), float(sol.obj_val),
                             int(sol.iterations), float(sol.solve_time))
