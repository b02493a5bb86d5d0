"""The convex subproblem as a direct sparse conic program for Clarabel, built once per shape.

Variables z = [x_1..x_N (6N) | u~_0..u~_{N-1} (3N) | s_0..s_{N-1} (N) | nu_0..nu_N (N+1)],
u = U_SCALE * u~ (mm/s internally, for conditioning). Rows (Clarabel: A z + s = b, s in K):
  zero cone   x_{j+1} - Phi_j x_j - Phi_j Gamma_j u_j = 0      (paper eq. 1b; x_0 fixed)
              x_{j_k} = w_k                                   (eq. 1c; a pinned waypoint)
              da = dex = dix = 0, dey - diy = 0 at x_{j_k}     (a waypoint region)
  nonneg      lo <= dlambda, v = dey <= hi at x_{j_k}           (a waypoint region: its
              domain box, docs/CONCEPTS.md "Waypoint regions")
  nonneg      a_x . x_j + a_u . u_j - nu_j <= a_x . xbar_j + a_u . ubar_j - cbar  (eq. 1d,
              linearised)
              nu >= 0
              |x_j - xbar_j|_inf <= r                          (trust region, metres)
  SOC(4)      ||u_j|| <= s_j
Objective: U_SCALE * sum s_j + w * sum nu_j. Only values of A, b and q change between SCP
iterations; the sparsity pattern is fixed, so Clarabel's data update is used.

The matrices are handed to Clarabel as `CscMatrix`: the attributes its Python binding
reads of a scipy.sparse.csc_matrix (data, indices, indptr, nnz, shape,
has_canonical_format), built here in numpy with the same canonical order (columns, then
rows ascending), so the solver gets the same data without importing scipy.sparse (about
0.1 s of every plan; tests/scp check the structure against scipy's).
"""

from __future__ import annotations

from dataclasses import dataclass

import clarabel
import numpy as np

U_SCALE = 1e-3  # impulse variable unit [m/s]
REGION_MARGIN_M = 1e-5  # a region's box is shrunk by this, so the solver's round-off (about
#                         1e-8 m here) keeps a moved waypoint inside its domain exactly


@dataclass(frozen=True)
class CscMatrix:
    """A compressed-sparse-column matrix in canonical form (sorted row indices in each
    column, no duplicates): what Clarabel reads of a scipy.sparse.csc_matrix."""

    data: np.ndarray      # (nnz,) float
    indices: np.ndarray   # (nnz,) row of each value
    indptr: np.ndarray    # (n + 1,) start of each column in data
    shape: tuple[int, int]
    has_canonical_format: bool = True

    @property
    def nnz(self) -> int:
        return int(self.indptr[-1])

    @classmethod
    def structure(cls, rows: np.ndarray, cols: np.ndarray, shape: tuple[int, int]
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(perm, indices, indptr) of the entries (rows, cols), all distinct: value i of
        the COO order is data[position] with perm[position] = i (scipy's COO -> CSC)."""
        rows, cols = np.asarray(rows, np.int64), np.asarray(cols, np.int64)
        perm = np.lexsort((rows, cols))   # by column, then row
        r, c = rows[perm], cols[perm]
        if r.size > 1 and np.any((np.diff(c) == 0) & (np.diff(r) == 0)):
            raise ValueError("duplicate entries in a sparse structure")
        indptr = np.zeros(shape[1] + 1, np.int64)
        np.cumsum(np.bincount(c, minlength=shape[1]), out=indptr[1:])
        return perm, r.astype(np.int32), indptr.astype(np.int32)

    @classmethod
    def zeros(cls, shape: tuple[int, int]) -> CscMatrix:
        """The all-zero matrix (no stored values)."""
        return cls(np.zeros(0), np.zeros(0, np.int32), np.zeros(shape[1] + 1, np.int32),
                   shape)


@dataclass(frozen=True)
class WaypointRegion:
    """The box a waypoint may move in: da = dex = dix = 0, dey = diy = v, dlambda in
    dlambda_m, v in v_m (signed), metres of scaled qnsROE."""

    dlambda_m: tuple[float, float]
    v_m: tuple[float, float]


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
                 settings: dict | None = None,
                 regions: list[WaypointRegion | None] | None = None) -> None:
        N = phi.shape[0]
        self.N, self.K, self.safety = N, (k_rows if safety else 0), safety
        J, K = N + 1, self.K
        nx, nu_, ns, nn = 6 * N, 3 * N, N, (J if safety else 0)
        self.ox, self.ou, self.os, self.on = 0, nx, nx + nu_, nx + nu_ + ns
        self.nvar = nx + nu_ + ns + nn
        self.x0 = np.asarray(x0, float)
        R: list[np.ndarray] = []
        C: list[np.ndarray] = []
        V: list[np.ndarray] = []
        count = [0]

        def add(rr: np.ndarray | int, cc: np.ndarray | int, vv: np.ndarray | float
                ) -> np.ndarray:
            """Append entries; return their positions in the value vector (shape of rr)."""
            rr, cc = np.broadcast_arrays(rr, cc)
            vv = np.broadcast_to(vv, rr.shape)
            R.append(rr.ravel())
            C.append(cc.ravel())
            V.append(np.asarray(vv, float).ravel())
            pos = count[0] + np.arange(rr.size).reshape(rr.shape)
            count[0] += rr.size
            return pos

        a6, a3 = np.arange(6), np.arange(3)
        jj = np.arange(N)
        # dynamics rows 6j..6j+5:  x_{j+1} - Phi_j x_j - Phi_j Gamma_j u_j = (Phi_0 x_0 if j = 0)
        rdyn = 6 * jj[:, None] + a6                                  # (N, 6)
        add(rdyn, self.ox + 6 * jj[:, None] + a6, 1.0)               # x_{j+1} at offset 6j
        if N > 1:
            add(rdyn[1:, :, None], self.ox + 6 * (jj[1:, None, None] - 1) + a6, -phi[1:])
        PG = np.einsum("jab,jbc->jac", phi, gamma[:N]) * U_SCALE
        add(rdyn[:, :, None], self.ou + 3 * jj[:, None, None] + a3, -PG)
        self._phi0 = np.array(phi[0], float)
        b = [np.concatenate([self._phi0 @ self.x0, np.zeros(6 * (N - 1))])]
        r = 6 * N
        # waypoint rows: a pinned waypoint fixes its state; a region fixes da, dex, dix and
        # dey - diy (then bounded below)
        wn = np.asarray(wp_nodes, dtype=np.int64)
        regs = list(regions) if regions is not None else [None] * wn.size
        boxes: list[tuple[int, WaypointRegion]] = []
        for k, (jk, reg) in enumerate(zip(wn, regs, strict=True)):
            col = self.ox + 6 * (int(jk) - 1)
            if reg is None:
                add(r + a6, col + a6, 1.0)
                b.append(np.asarray(wp_states[k], float))
                r += 6
            else:
                add(r + np.arange(3), col + np.array([0, 2, 4]), 1.0)
                add(np.array([r + 3, r + 3]), col + np.array([3, 5]), np.array([1.0, -1.0]))
                b.append(np.zeros(4))
                r += 4
                boxes.append((col, reg))
        self.n_zero = r
        # region boxes: dlambda <= hi, -dlambda <= -lo, dey <= hi, -dey <= -lo
        for col, reg in boxes:
            m = REGION_MARGIN_M
            add(r + np.arange(4), col + np.array([1, 1, 3, 3]),
                np.array([1.0, -1.0, 1.0, -1.0]))
            b.append(np.array([reg.dlambda_m[1] - m, -(reg.dlambda_m[0] + m),
                               reg.v_m[1] - m, -(reg.v_m[0] + m)]))
            r += 4
        self.r_safety = r
        if safety:
            rs = r + np.arange(J * K).reshape(J, K)                   # row of (node j, slot k)
            self._pos_ax = add(rs[1:, :, None], self.ox + 6 * (np.arange(1, J)[:, None, None] - 1)
                               + a6, 0.0)                             # (N, K, 6)
            self._pos_au = add(rs[:N, :, None], self.ou + 3 * jj[:, None, None] + a3, 0.0)
            add(rs, self.on + np.arange(J)[:, None], -1.0)
            b.append(np.zeros(J * K))
            r += J * K
            add(r + np.arange(J), self.on + np.arange(J), -1.0)      # nu >= 0
            b.append(np.zeros(J))
            r += J
            self.r_trust = r
            add(r + np.arange(nx), self.ox + np.arange(nx), 1.0)
            add(r + nx + np.arange(nx), self.ox + np.arange(nx), -1.0)
            b.append(np.zeros(2 * nx))
            r += 2 * nx
        self.n_nonneg = r - self.n_zero
        # second-order cones (s_j, u_j)
        self.r_soc = r
        add(r + 4 * jj, self.os + jj, -1.0)
        add(r + 4 * jj[:, None] + 1 + a3, self.ou + 3 * jj[:, None] + a3, -1.0)
        b.append(np.zeros(4 * N))
        r += 4 * N
        self.m = r
        Ra, Ca = np.concatenate(R), np.concatenate(C)
        self._vals = np.concatenate(V)
        # permutation from our value order to CSC data order (no value is ever dropped)
        self._perm, self._indices, self._indptr = CscMatrix.structure(Ra, Ca, (r, self.nvar))
        self.b = np.concatenate(b)
        self.q = np.zeros(self.nvar)
        self.q[self.os:self.os + ns] = U_SCALE
        if safety:
            self.q[self.on:] = 10.0
        self.cones = [clarabel.ZeroConeT(self.n_zero)]
        if self.n_nonneg:
            self.cones.append(clarabel.NonnegativeConeT(self.n_nonneg))
        self.cones += [clarabel.SecondOrderConeT(4)] * N
        st = clarabel.DefaultSettings()
        st.verbose = False
        st.presolve_enable = False
        st.input_sparse_dropzeros = False
        for k, v in (settings or {}).items():
            setattr(st, k, v)
        self._settings = st
        self._solver: clarabel.DefaultSolver | None = None
        self.P = CscMatrix.zeros((self.nvar, self.nvar))

    # --- data updates ------------------------------------------------------------------
    def _A(self) -> CscMatrix:
        return CscMatrix(self._vals[self._perm], self._indices, self._indptr,
                         (self.m, self.nvar))

    def set_safety(self, a_x: np.ndarray, a_u: np.ndarray, rhs: np.ndarray) -> None:
        """Rows a_x (J, K, 6) . x_j + a_u (J, K, 3) . u_j - nu_j <= rhs (J, K); u in m/s.
        a_x of node 0 and a_u of node N are ignored (x_0 is data, u_N does not exist)."""
        self._vals[self._pos_ax] = a_x[1:]
        self._vals[self._pos_au] = a_u[:self.N] * U_SCALE
        self.b[self.r_safety:self.r_safety + (self.N + 1) * self.K] = rhs.ravel()

    def set_trust(self, xbar: np.ndarray, radius_m: float) -> None:
        nx = 6 * self.N
        flat = xbar[1:].ravel()
        self.b[self.r_trust:self.r_trust + nx] = radius_m + flat
        self.b[self.r_trust + nx:self.r_trust + 2 * nx] = radius_m - flat

    def set_weight(self, w: float) -> None:
        self.q[self.on:] = w

    def set_x0(self, x0: np.ndarray) -> None:
        """Another start state x_0 (data of the first dynamics row, Phi_0 x_0). The sparse
        structure stays; Clarabel's solver is set up again at the next solve (its data
        update keeps the equilibration of the first data, so a restarted problem would
        otherwise depend on the start it was first solved from)."""
        self.x0 = np.asarray(x0, float).copy()
        self.b[:6] = self._phi0 @ self.x0
        self._solver = None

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
