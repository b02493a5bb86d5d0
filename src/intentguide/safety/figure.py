"""The safety figure: the fan of free-drift arcs after every burn around the keep-out
zone (truth if computed, else the linear model), the worst one highlighted, missed-burn
drifts dashed; and the keep-out distance ratio against drift time."""

from __future__ import annotations

from io import BytesIO
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..schemas import write_bytes_atomic

if TYPE_CHECKING:
    from .report import SafetyReport

_PANELS = (("R-T plane (along-track, radial)", 1, 0), ("R-N plane (cross-track, radial)",
                                                        2, 0))


SAFETY_DPI = 110
PNG_COMPRESS_LEVEL = 3
"""zlib level of the PNG figures (lossless at every level)."""


def plot_safety(report: SafetyReport, path: str | Path) -> Path:
    """Write the figure of a safety report (`safety.report.SafetyReport`) atomically."""
    p = Path(path)
    return write_bytes_atomic(p, figure_bytes(safety_figure(report),
                                              p.suffix.lstrip(".").lower() or "png"))


def safety_png(report: SafetyReport) -> bytes:
    """plot_safety's PNG, in memory (what `plan` renders in its figure process)."""
    return figure_bytes(safety_figure(report))


def figure_bytes(fig: Any, fmt: str = "png", dpi: int = SAFETY_DPI) -> bytes:
    """The rendered file of a Figure, in memory (also `plotting`'s renderer)."""
    buf = BytesIO()
    # zlib level 3 instead of Pillow's 6: the same pixels, files about 5 % larger, about
    # 0.07 s less CPU per figure of `plan`
    extra = {"pil_kwargs": {"compress_level": PNG_COMPRESS_LEVEL}} if fmt == "png" else {}
    fig.savefig(buf, format=fmt, dpi=dpi, **extra)
    return buf.getvalue()


def _arcs(ax: Any, guaranteed: np.ndarray, missed: np.ndarray) -> None:
    """Draw the arcs (k, T, 2) (x, y columns) after a burn (grey) and with the burn missed
    (orange, dashed) as one line collection each: one artist per style instead of one per
    arc (a `plan` draws about 35 arcs in each of three panels), the same lines. Arcs
    without points are skipped; the axes' limits include every arc."""
    from matplotlib.collections import LineCollection

    styles: tuple[tuple[np.ndarray, dict[str, Any]], ...] = (
        (guaranteed, {"colors": "0.55", "linewidths": 0.6, "alpha": 0.7}),
        (missed, {"colors": "tab:orange", "linewidths": 0.6, "linestyles": "--",
                  "alpha": 0.5}))
    for arcs, style in styles:
        if arcs.shape[0] and arcs.shape[1]:
            ax.add_collection(LineCollection(list(arcs), **style))
            ax.update_datalim(arcs.reshape(-1, 2))
    ax.autoscale_view()


def safety_figure(report: SafetyReport) -> Any:
    """The matplotlib Figure of plot_safety (pyplot-free)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.patches import Ellipse

    arcs = report.arcs
    rtn = arcs.rtn_m
    src = "truth (J2)" if arcs.source == "truth" else "linear model"
    kinds = arcs.kinds
    tau_h = np.asarray(arcs.tau_s) / 3600.0
    axes_m = report.keep_out["semi_axes_rtn_m"]
    w = 1.0 / np.asarray(axes_m, float) ** 2
    d = np.sqrt(np.sum(rtn * rtn * w, axis=-1))                       # (k, T)
    guaranteed = [i for i, k in enumerate(kinds) if k != "missed_burn"]
    worst = min(guaranteed, key=lambda i: d[i].min())
    fig = Figure(figsize=(16, 5.2))
    FigureCanvasAgg(fig)  # no pyplot: no global figure state, a lighter import
    ax = fig.subplots(1, 3)
    missed = [i for i, k in enumerate(kinds) if k == "missed_burn"]
    others = [i for i in guaranteed if i != worst]
    for a, (title, ix, iy) in zip(ax[:2], _PANELS, strict=True):
        _arcs(a, rtn[others][:, :, [ix, iy]], rtn[missed][:, :, [ix, iy]])
        a.plot(rtn[worst, :, ix], rtn[worst, :, iy], color="tab:red", lw=2.0,
               label=f"worst: node {int(arcs.nodes[worst])}, min d = "
                     f"{d[worst].min():.2f}")
        a.plot(rtn[worst, 0, ix], rtn[worst, 0, iy], "o", color="tab:red")
        a.add_patch(Ellipse((0, 0), 2 * axes_m[ix], 2 * axes_m[iy], fc="tab:red", alpha=0.15,
                            ec="tab:red"))
        a.set_xlabel(f"{'RTN'[ix]} [m]")
        a.set_ylabel(f"{'RTN'[iy]} [m]")
        a.set_title(title)
        a.set_aspect("equal", adjustable="datalim")
        a.grid(alpha=0.3)
    ax[0].plot([], [], color="0.55", lw=0.6, label="after a burn")
    ax[0].plot([], [], color="tab:orange", lw=0.6, ls="--", label="burn missed")
    ax[0].legend(fontsize=8, loc="best")
    a = ax[2]
    tau = np.broadcast_to(tau_h, d.shape)
    _arcs(a, np.stack([tau, d], axis=-1)[others], np.stack([tau, d], axis=-1)[missed])
    a.plot(tau_h, d[worst], color="tab:red", lw=2.0)
    a.axhline(1.0, color="k", lw=1.0)
    a.set_ylim(0.0, max(3.0, 1.1 * float(np.percentile(d, 5))))
    a.set_xlabel("drift time after the burn [h]")
    a.set_ylabel("keep-out distance ratio d (1 = boundary)")
    a.set_title("distance to the keep-out zone")
    a.grid(alpha=0.3)
    mc = report.monte_carlo
    sub = (f"; MC p = {mc['p_trajectory']:.2e} ({mc['draws_per_burn']} draws/burn)"
           if mc else "")
    fig.suptitle(f"Passive safety, {report.drift_orbits:g} orbit(s) of free drift after "
                 f"{report.n_burns} burns, {src}; max c (dense) = "
                 f"{report.max_c_dense:.3g}{sub}", fontsize=10)
    # fixed margins (tight_layout measured about 0.2 s of a `plan` run)
    fig.subplots_adjust(left=0.045, right=0.99, bottom=0.11, top=0.87, wspace=0.22)
    return fig
