"""Figures of a trajectory (`scp.trajectory.Trajectory`; matplotlib, Agg backend, written
atomically)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .astro.stm import control_matrix, rtn_map, stm_j2
from .metrics import metrics_from_trajectory
from .safety.figure import figure_bytes
from .safety.start import koz_of
from .schemas import write_bytes_atomic

if TYPE_CHECKING:
    from .safety.koz import KeepOutZone
    from .scp.trajectory import Trajectory

SAMPLES_PER_STEP = 10
"""Free-drift samples drawn per step between nodes."""


def dense_rtn(traj: Trajectory, samples_per_step: int = SAMPLES_PER_STEP
              ) -> tuple[np.ndarray, np.ndarray]:
    """(times (N S + 1,), RTN positions (N S + 1, 3)) of the controlled trajectory: free
    drift Phi(t, t_j)(x_j + Gamma(t_j) u_j) between nodes (linear J2 model), then Psi."""
    chief = traj.chief
    t, x, u = traj.t_s, traj.roe_m, traj.dv_rtn_mps
    S = int(samples_per_step)
    ts = t[:-1, None] + (np.arange(S) / S)[None, :] * np.diff(t)[:, None]     # (N, S)
    post = x[:-1] + np.einsum("nij,nj->ni", control_matrix(chief, t[:-1]), u)
    xs = np.einsum("nsij,nj->nsi", stm_j2(chief, t[:-1, None], ts), post)    # (N, S, 6)
    pos = np.einsum("nsij,nsj->nsi", rtn_map(chief, ts)[..., :3, :], xs)
    return (np.concatenate([ts.ravel(), t[-1:]]),
            np.concatenate([pos.reshape(-1, 3), traj.rtn_m[-1:]]))


def waypoint_rtn(traj: Trajectory) -> tuple[list[int], np.ndarray, list[str]]:
    """(nodes j_k, commanded RTN positions Psi(t_jk) w_k [m] (K, 3), behaviours) of the
    waypoints that fall on the trajectory's grid: where the plan asks the deputy to be,
    whether or not the trajectory got there (D'Amico 2010 map, astro.stm.rtn_map)."""
    wps = traj.waypoints.waypoints if traj.waypoints is not None else []
    t = traj.t_s
    keep = [(j, w) for j, w in zip(traj.waypoint_nodes, wps, strict=True) if j < len(t)]
    if not keep:
        return [], np.zeros((0, 3)), []
    nodes = [j for j, _ in keep]
    roe = np.asarray([w.roe_m for _, w in keep], float)
    pos = np.einsum("kij,kj->ki", rtn_map(traj.chief, t[nodes])[:, :3, :], roe)
    return nodes, pos, [str(w.behavior) for _, w in keep]


TRAJECTORY_DPI = 120


def _save_atomic(fig: Any, path: Path) -> None:
    """Render to memory, then write through the one atomic writer (temp file + rename)."""
    write_bytes_atomic(path, figure_bytes(fig, path.suffix.lstrip(".").lower() or "png",
                                          TRAJECTORY_DPI))


# projections: (title, x axis index, y axis index); RTN = 0, 1, 2
_AXES = "RTN"
_PANELS = (("R-T plane", 1, 0), ("N-T plane", 1, 2), ("R-N plane", 2, 0))

IMPULSE_VISIBLE_MPS = 1e-4
"""Impulses with |dv| below 0.1 mm/s are not drawn (numerically zero for the SCP and too
small to see); the legend states the threshold and how many were left out."""
IMPULSE_AREA_PT2 = (15.0, 220.0)
"""Marker area [pt^2] of the smallest drawable and of the largest impulse (area ~ |dv|)."""
RESULT_STATUSES = ("converged", "propagated")
"""Statuses whose trajectory is a result; any other is marked NOT CONVERGED in the title."""
ARROWS_PER_SEGMENT = 2
"""Direction-of-motion arrows drawn along each segment."""
_FREE_COLOUR = "tab:gray"
_SEGMENT_COLOURS = ("tab:blue", "tab:orange", "tab:purple", "tab:brown", "tab:pink",
                    "tab:olive", "tab:cyan", "navy")
"""Segment k's colour (cycled); none is the keep-out red, the start green, the waypoint gold
or the impulse black."""


def _segments(n_steps: int, wp_nodes: list[int], behaviours: list[str]
              ) -> list[tuple[int, int, str | None]]:
    """(first step, end step, behaviour or None) covering steps 0..n_steps: segment k runs
    from waypoint k-1's node to waypoint k's; steps after the last waypoint are free drift."""
    out: list[tuple[int, int, str | None]] = []
    j0 = 0
    for j, b in zip(wp_nodes, behaviours, strict=True):
        if j > j0:
            out.append((j0, j, b))
            j0 = j
    if j0 < n_steps:
        out.append((j0, n_steps, None))
    return out


def _arrow(ax: Any, p: np.ndarray, i: int, ix: int, iy: int, colour: Any) -> None:
    ax.annotate("", xy=(p[i + 1, ix], p[i + 1, iy]), xytext=(p[i, ix], p[i, iy]),
                arrowprops={"arrowstyle": "-|>", "color": colour, "lw": 1.2,
                            "mutation_scale": 14, "shrinkA": 0, "shrinkB": 0})


def koz_range_lines(ax: Any, koz: KeepOutZone, sphere_label: str, **style: Any) -> None:
    """The keep-out zone on a range-over-time panel: a sphere's radius (labelled
    `sphere_label`); an ellipsoid's smallest semi-axis (a range below it is inside) and
    largest, dotted (a range above it is outside). `style`: the first line's."""
    lo, hi = min(koz.semi_axes_rtn_m), max(koz.semi_axes_rtn_m)
    if lo == hi:
        ax.axhline(lo, color="tab:red", label=sphere_label, **style)
        return
    ax.axhline(lo, color="tab:red", label=f"keep-out, smallest semi-axis {lo:g} m", **style)
    ax.axhline(hi, color="tab:red", ls=":", label=f"keep-out, largest semi-axis {hi:g} m")


def trajectory_figure(traj: Trajectory) -> Any:
    """The matplotlib Figure of plot_trajectory (a pyplot-free Figure: nothing to close)."""
    from matplotlib.figure import Figure  # no pyplot: no global figure state, faster import
    from matplotlib.patches import Circle, Ellipse

    r_koz = float(traj.scenario.r_koz_m)
    koz = koz_of(traj.scenario)  # the zone in force: the sphere, or the ellipsoid replacing it
    S = SAMPLES_PER_STEP
    t_d, p_d = dense_rtn(traj, S)
    nodes = traj.rtn_m
    t_n = traj.t_s
    n_steps = len(t_n) - 1
    dv = traj.dv_rtn_mps
    dvn = np.linalg.norm(dv, axis=1)
    imp = np.flatnonzero(dvn >= IMPULSE_VISIBLE_MPS)
    hidden = int(np.count_nonzero((dvn > 0.0) & (dvn < IMPULSE_VISIBLE_MPS)))
    wp_nodes, wp_pos, wp_beh = waypoint_rtn(traj)
    segments = _segments(n_steps, wp_nodes, wp_beh)
    truth = traj.truth_rtn_m
    status = traj.status

    from matplotlib.backends.backend_agg import FigureCanvasAgg

    fig = Figure(figsize=(12, 10.5))
    FigureCanvasAgg(fig)  # drawable (fig.canvas.draw()) without pyplot
    axs = fig.subplots(2, 2)
    for ax, (title, ix, iy) in zip(axs.flat[:3], _PANELS, strict=True):
        if koz.is_sphere:
            ax.add_patch(Circle((0.0, 0.0), r_koz, color="tab:red", alpha=0.2,
                                label=f"keep-out sphere, r = {r_koz:g} m"))
        else:  # the ellipsoid's section in this plane (x: axis ix, y: axis iy)
            semi = koz.semi_axes_rtn_m
            ax.add_patch(Ellipse((0.0, 0.0), 2.0 * semi[ix], 2.0 * semi[iy], color="tab:red",
                                 alpha=0.2, label=koz.describe()))
        for k, (j0, j1, b) in enumerate(segments):
            seg = p_d[j0 * S:j1 * S + 1]
            colour = (_FREE_COLOUR if b is None
                      else _SEGMENT_COLOURS[k % len(_SEGMENT_COLOURS)])
            label = ("free drift" if b is None else f"segment {k + 1}: {b}"
                     if status in RESULT_STATUSES else f"segment {k + 1} (planned {b})")
            ax.plot(seg[:, ix], seg[:, iy], "-", color=colour, lw=1.6, label=label)
            for a in range(ARROWS_PER_SEGMENT):
                i = j0 * S + int((a + 0.5) / ARROWS_PER_SEGMENT * (j1 - j0) * S)
                _arrow(ax, p_d, min(i, len(p_d) - 2), ix, iy, colour)
        ax.plot(nodes[:, ix], nodes[:, iy], ".", color="0.35", ms=3, label="nodes")
        if truth is not None:
            ax.plot(truth[:, ix], truth[:, iy], "x", color="k", ms=4, label="truth (nodes)")
        ax.plot(nodes[0, ix], nodes[0, iy], "o", color="tab:green", ms=9, mec="k",
                label="start (t = 0)")
        ax.plot(nodes[-1, ix], nodes[-1, iy], "s", color="tab:green", ms=7, mec="k",
                mfc="none", label="end")
        if wp_nodes:
            ax.plot(wp_pos[:, ix], wp_pos[:, iy], "*", color="gold", ms=15, mec="k",
                    mew=0.6, ls="none", label="waypoints (commanded, Psi(w))",
                    gid="waypoints")
            for k, b in enumerate(wp_beh):
                ax.annotate(f"w{k + 1} {b}", (wp_pos[k, ix], wp_pos[k, iy]),
                            xytext=(6, 6), textcoords="offset points", fontsize=7)
        if imp.size:
            lo, hi = IMPULSE_AREA_PT2
            size = lo + (hi - lo) * dvn[imp] / dvn[imp].max()
            extra = f"; {hidden} smaller not drawn" if hidden else ""
            ax.scatter(nodes[imp, ix], nodes[imp, iy], s=size, facecolors="none",
                       edgecolors="k", lw=0.9,
                       label=(f"impulses >= {IMPULSE_VISIBLE_MPS * 1e3:g} mm/s (area ~ |dv|, "
                              f"max {dvn.max():.3g} m/s{extra})"))
        ax.set_xlabel(f"{_AXES[ix]} [m]")
        ax.set_ylabel(f"{_AXES[iy]} [m]")
        ax.set_title(f"{title} (equal scales)")
        ax.grid(True, alpha=0.3)
        ax.set_aspect("equal", adjustable="datalim")
    handles, labels = axs[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=3, fontsize=8, frameon=False)

    ax = axs[1, 1]
    hours = 3600.0
    ax.plot(t_d / hours, np.linalg.norm(p_d, axis=1), "-", color="tab:blue", lw=1.2,
            label="range (linear model)")
    if truth is not None:
        ax.plot(t_n / hours, np.linalg.norm(truth, axis=1), "x", color="k", ms=4,
                label="range (truth, nodes)")
    if wp_nodes:
        ax.plot(t_n[wp_nodes] / hours, np.linalg.norm(wp_pos, axis=1), "*",
                color="gold", ms=12, mec="k", mew=0.5, ls="none",
                label="waypoints (commanded)")
    koz_range_lines(ax, koz, "r_koz", ls="--")
    ax.set_ylim(bottom=0.0)
    ax.set_xlabel("time [h]")
    ax.set_ylabel("range [m]")
    ax.set_title("range")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, loc="best")

    fig.suptitle(_title(traj, status, n_steps))
    n_rows = -(-len(labels) // 3)
    # fixed margins, room for the legend rows (tight_layout measured about 0.25 s of `plan`)
    fig.subplots_adjust(left=0.07, right=0.985, top=0.935, bottom=0.075 + 0.022 * n_rows,
                        hspace=0.22, wspace=0.2)
    return fig


def _title(traj: Trajectory, status: str, n_steps: int) -> str:
    """Mission, status and the headline metrics; a run that is not a result says so and
    shows no metrics as if they were results."""
    mission = traj.scenario.mission or "no mission"
    if status not in RESULT_STATUSES:
        return (f"{mission}: NOT CONVERGED (status {status}), N = {n_steps} steps; the "
                "drawn trajectory is not a solution")
    metrics = traj.metrics
    if metrics is None:
        metrics = metrics_from_trajectory(traj)
    return (f"{mission}: {status}, fuel {metrics['fuel_mps']:.4g} m/s, safety margin "
            f"{metrics['safety_margin_m']:.3g} m, N = {n_steps} steps")


def plot_trajectory(traj: Trajectory, path: str | Path) -> Path:
    """2x2 figure of a trajectory: R-T, N-T, R-N projections at equal axis scales
    (densified between nodes, each segment coloured by its behaviour with arrows in the
    direction of motion; the keep-out zone in force, sphere or ellipsoid; start and end;
    waypoints at their commanded positions Psi(w), labelled; impulses above
    IMPULSE_VISIBLE_MPS sized by |dv|; truth_rtn_m when present) and the range over time
    with the zone's range bounds. The title marks a run that did not converge. Written
    atomically to `path`; returns the path."""
    path = Path(path)
    _save_atomic(trajectory_figure(traj), path)
    return path


def trajectory_png(traj: Trajectory) -> bytes:
    """plot_trajectory's PNG, in memory (what `plan` renders in its figure process)."""
    return figure_bytes(trajectory_figure(traj), "png", TRAJECTORY_DPI)


def warm_up() -> bytes:
    """Import the figures' matplotlib modules and render a small labelled figure (font
    loading, the Agg canvas), so that a forked figure process given this first spends the
    import while the caller computes the trajectory (`plan`); returns that PNG."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.patches import Circle, Ellipse  # noqa: F401  (the figures' patches)

    fig = Figure(figsize=(1.0, 1.0))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    ax.plot([0.0, 1.0], [0.0, 1.0], label="x")
    ax.set_title("t")
    ax.legend()
    return figure_bytes(fig, "png", 10)
