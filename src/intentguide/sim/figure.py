"""The simulation figure: the true range of every run over time as envelopes (min-max,
5-95 %, median) against the keep-out radius and the nominal plan's range; and the
dispersion of the true arrival states at each waypoint (mean qnsROE, dlambda against dey)
with 3-sigma ellipses of their sample covariance and the waypoints' domain boxes."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ..plotting import dense_rtn, koz_range_lines
from ..safety.figure import figure_bytes
from ..scenario.domains import boxes
from ..schemas import write_bytes_atomic
from ..scp.trajectory import Trajectory
from .engine import Simulation
from .settings import SAMPLES_PER_STEP

SIM_DPI = 110
ELLIPSE_SIGMA = 3.0


def range_matrix(sim: Simulation) -> tuple[np.ndarray, np.ndarray]:
    """(t_s (T,), ranges (runs, T) [m], NaN after a run's end) on the simulation's
    sample grid t = i dt / SAMPLES_PER_STEP."""
    T = max((r.range_m.size for r in sim.records), default=1)
    out = np.full((len(sim.records), T), np.nan)
    for i, r in enumerate(sim.records):
        out[i, :r.range_m.size] = r.range_m
    return np.arange(T) * sim.flown.dt_s / SAMPLES_PER_STEP, out


def _nominal_range(sim: Simulation) -> tuple[np.ndarray, np.ndarray]:
    f = sim.flown
    t, pos = dense_rtn(Trajectory.of_arrays(f.scenario, f.t_s, f.x_m, f.u_mps, "converged"))
    return t[:-1], np.linalg.norm(pos[:-1], axis=1)


def simulation_figure(sim: Simulation, summary: dict[str, Any]) -> Any:
    """The matplotlib Figure (pyplot-free)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.patches import Ellipse, Rectangle

    fig = Figure(figsize=(14, 5.2))
    FigureCanvasAgg(fig)
    ax = fig.subplots(1, 2, gridspec_kw={"width_ratios": [1.6, 1]})
    t, rng = range_matrix(sim)
    th = t / 3600.0
    alive = np.any(np.isfinite(rng), axis=0)
    th, rng = th[alive], rng[:, alive]
    if rng.shape[0]:
        lo, p5, med, p95, hi = np.nanpercentile(rng, [0, 5, 50, 95, 100], axis=0)
        ax[0].fill_between(th, lo, hi, color="tab:blue", alpha=0.15, label="min-max")
        ax[0].fill_between(th, p5, p95, color="tab:blue", alpha=0.35, label="5-95 %")
        ax[0].plot(th, med, color="tab:blue", lw=1.2, label="median")
    tn, rn = _nominal_range(sim)
    ax[0].plot(tn / 3600.0, rn, color="black", lw=0.8, ls="--", label="nominal (linear)")
    koz = sim.flown.koz
    koz_range_lines(ax[0], koz, koz.describe(), lw=1.2)
    ax[0].set_xlabel("time [h]")
    ax[0].set_ylabel("true range [m]")
    ax[0].set_ylim(bottom=0.0)
    ax[0].legend(loc="upper right", fontsize=8)
    s = summary
    ax[0].set_title(f"{s['runs']} runs, replan {s['replan']}: keep-out entries "
                    f"{s['koz_entries']}, in target domain {s['terminal_in_domain']}/"
                    f"{s['runs']}, min range {s['min_range_m']['min']:.1f} m", fontsize=10)
    f = sim.flown
    table = boxes(f.scale)
    drawn: set[str] = set()
    for k, dom in enumerate(f.domains):
        arr = np.array([np.asarray(r.waypoint_roe_m)[k] for r in sim.records
                        if np.all(np.isfinite(np.asarray(r.waypoint_roe_m)[k]))])
        colour = f"C{k % 10}"
        if dom not in drawn:
            box = table[dom]
            sign = 1 if f.wp_states_m[k][3] >= 0 else -1
            v0, v1 = box.v_range(sign)
            ax[1].add_patch(Rectangle((box.dlambda_m[0], v0), box.dlambda_m[1] - box.dlambda_m[0],
                                      v1 - v0, fill=False, ec="gray", ls=":", lw=1.0))
            ax[1].annotate(f"domain {dom}", (box.dlambda_m[0], v1), fontsize=8, color="gray")
            drawn.add(dom)
        ax[1].plot(*f.wp_states_m[k][[1, 3]], marker="*", ms=11, color=colour, mec="black",
                   ls="none", label=f"waypoint {k + 1} ({dom})")
        if arr.shape[0] >= 3:
            pts = arr[:, [1, 3]]
            ax[1].scatter(pts[:, 0], pts[:, 1], s=4, color=colour, alpha=0.4)
            cov = np.cov(pts.T)
            w, v = np.linalg.eigh(cov)
            ang = float(np.degrees(np.arctan2(v[1, 1], v[0, 1])))
            ax[1].add_patch(Ellipse(tuple(pts.mean(axis=0)),
                                    2 * ELLIPSE_SIGMA * np.sqrt(max(w[1], 0.0)),
                                    2 * ELLIPSE_SIGMA * np.sqrt(max(w[0], 0.0)), angle=ang,
                                    fill=False, ec=colour, lw=1.5))
    ax[1].set_xlabel("dlambda [m] (mean qnsROE, truth)")
    ax[1].set_ylabel("dey [m]")
    ax[1].set_title(f"arrival at the waypoints, {ELLIPSE_SIGMA:g}-sigma ellipses", fontsize=10)
    ax[1].legend(loc="best", fontsize=8)
    ax[1].autoscale_view()
    fig.tight_layout()
    return fig


def plot_simulation(sim: Simulation, summary: dict[str, Any], path: str | Path) -> Path:
    """Write the figure atomically (PNG unless the suffix says otherwise)."""
    p = Path(path)
    return write_bytes_atomic(p, figure_bytes(simulation_figure(sim, summary),
                                              p.suffix.lstrip(".").lower() or "png", SIM_DPI))
