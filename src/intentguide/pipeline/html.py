"""A self-contained interactive HTML view of a trajectory (no JavaScript library, no
network): four SVG panels (R-T, N-T, R-N, range over time) with the keep-out zone, and a
tooltip on every node (time, RTN position, range, impulse, waypoint) when hovered."""

from __future__ import annotations

import html

import numpy as np

from ..plotting import RESULT_STATUSES, dense_rtn, waypoint_rtn
from ..scp.trajectory import Trajectory

_W, _H, _PAD = 460, 340, 48
_PANELS = (("R-T plane", "T [m]", "R [m]"), ("N-T plane", "T [m]", "N [m]"),
           ("R-N plane", "N [m]", "R [m]"), ("range", "time [h]", "range [m]"))

_CSS = """
body { font-family: sans-serif; margin: 1em; color: #222; }
.grid { display: grid; grid-template-columns: repeat(2, 480px); gap: 8px; }
svg { background: #fff; border: 1px solid #ccc; }
circle.node { fill: #1f77b4; opacity: 0.55; }
circle.node:hover { fill: #d62728; opacity: 1; r: 6; }
polygon.wp { fill: #ff7f0e; stroke: #000; stroke-width: 0.6; }
.wp-label { font-size: 10px; fill: #333; }
circle.start { fill: #2ca02c; }
.koz { fill: #d62728; opacity: 0.18; }
.grid { stroke: #ddd; stroke-width: 0.6; }
text { font-size: 11px; }
table { border-collapse: collapse; margin-top: 1em; }
td, th { border: 1px solid #ccc; padding: 2px 8px; text-align: left; }
"""


def _nice_ticks(lo: float, hi: float, n: int = 5) -> list[float]:
    """Round tick values covering [lo, hi] (steps of 1, 2 or 5 times a power of ten)."""
    span = max(hi - lo, 1e-9)
    raw = span / n
    mag = 10 ** np.floor(np.log10(raw))
    step = min((m * mag for m in (1, 2, 5, 10) if m * mag >= raw), default=10 * mag)
    first = np.ceil(lo / step) * step
    return [float(v) + 0.0 if abs(v) > 1e-12 * span else 0.0
            for v in np.arange(first, hi + 1e-9 * span, step)]


class _Frame:
    """Affine map from data (x, y) to SVG pixels of one panel, equal scales if `equal`."""

    def __init__(self, xs: np.ndarray, ys: np.ndarray, equal: bool) -> None:
        x0, x1 = float(xs.min()), float(xs.max())
        y0, y1 = float(ys.min()), float(ys.max())
        dx, dy = max(x1 - x0, 1e-9), max(y1 - y0, 1e-9)
        sx, sy = (_W - 2 * _PAD) / dx, (_H - 2 * _PAD) / dy
        if equal:
            sx = sy = min(sx, sy)
        self.sx, self.sy = sx, sy
        self.cx, self.cy = (x0 + x1) / 2, (y0 + y1) / 2
        hx, hy = (_W - 2 * _PAD) / (2 * sx), (_H - 2 * _PAD) / (2 * sy)
        self.bounds = (self.cx - hx, self.cx + hx, self.cy - hy, self.cy + hy)

    def __call__(self, x: float, y: float) -> tuple[float, float]:
        return (_W / 2 + (x - self.cx) * self.sx, _H / 2 - (y - self.cy) * self.sy)

    def grid(self) -> str:
        x0, x1, y0, y1 = self.bounds
        out = []
        for v in _nice_ticks(x0, x1):
            px, _ = self(v, 0.0)
            out.append(f'<line class="grid" x1="{px:.1f}" x2="{px:.1f}" y1="{_PAD}" '
                       f'y2="{_H - _PAD}"/><text x="{px:.1f}" y="{_H - _PAD + 13}" '
                       f'text-anchor="middle">{v:.4g}</text>')
        for v in _nice_ticks(y0, y1):
            _, py = self(0.0, v)
            out.append(f'<line class="grid" x1="{_PAD}" x2="{_W - _PAD}" y1="{py:.1f}" '
                       f'y2="{py:.1f}"/><text x="{_PAD - 3}" y="{py + 4:.1f}" '
                       f'text-anchor="end">{v:.4g}</text>')
        return "".join(out)


def _panel(title: str, xl: str, yl: str, curve: np.ndarray, nodes: np.ndarray,
           tips: list[str], wp: set[int], koz: float, kind: str,
           marks: list[tuple[float, float, str]] | None = None) -> str:
    """kind: "plane" (keep-out circle at the origin), "plane-equal" (same, equal axis
    scales) or "range" (keep-out line at range = koz). `marks`: the waypoints at their
    commanded positions (x, y, label), drawn as labelled diamonds."""
    marks = marks or []
    xs = np.concatenate([curve[:, 0], nodes[:, 0], [m[0] for m in marks]])
    ys = np.concatenate([curve[:, 1], nodes[:, 1], [m[1] for m in marks]])
    if kind == "range":
        ys = np.append(ys, 0.0)
    else:
        xs, ys = np.append(xs, [-koz, koz]), np.append(ys, [-koz, koz])
    fr = _Frame(xs, ys, equal=kind == "plane-equal")
    parts = [f'<svg width="{_W}" height="{_H}" viewBox="0 0 {_W} {_H}">',
             f'<text x="{_W / 2}" y="16" text-anchor="middle" font-weight="bold">'
             f'{html.escape(title)}</text>',
             f'<text x="{_W / 2}" y="{_H - 6}" text-anchor="middle">{html.escape(xl)}</text>',
             f'<text x="10" y="{_H / 2}" transform="rotate(-90 10 {_H / 2})" '
             f'text-anchor="middle">{html.escape(yl)}</text>', fr.grid()]
    if kind == "range":
        (xa, yy), (xb, _) = fr(fr.bounds[0], koz), fr(fr.bounds[1], koz)
        parts.append(f'<line x1="{xa:.1f}" x2="{xb:.1f}" y1="{yy:.1f}" y2="{yy:.1f}" '
                     f'stroke="#d62728" stroke-dasharray="4 3"><title>r_koz = {koz:g} m'
                     f'</title></line>')
    else:
        ox, oy = fr(0.0, 0.0)
        parts.append(f'<ellipse class="koz" cx="{ox:.1f}" cy="{oy:.1f}" '
                     f'rx="{koz * fr.sx:.1f}" ry="{koz * fr.sy:.1f}"><title>keep-out zone, '
                     f'r = {koz:g} m</title></ellipse>')
    pts = " ".join(f"{px:.1f},{py:.1f}" for px, py in (fr(a, b) for a, b in curve))
    parts.append(f'<polyline points="{pts}" fill="none" stroke="#1f77b4" '
                 f'stroke-width="1.2"/>')
    for j, ((a, b), tip) in enumerate(zip(nodes, tips, strict=True)):
        px, py = fr(float(a), float(b))
        cls = "node start" if j == 0 else "node"
        rad = 5 if j == 0 else 3
        parts.append(f'<circle class="{cls}" cx="{px:.1f}" cy="{py:.1f}" r="{rad}">'
                     f'<title>{html.escape(tip)}</title></circle>')
    for a, b, label in marks:
        px, py = fr(float(a), float(b))
        parts.append(f'<polygon class="wp" points="{px:.1f},{py - 7:.1f} {px + 7:.1f},'
                     f'{py:.1f} {px:.1f},{py + 7:.1f} {px - 7:.1f},{py:.1f}"><title>'
                     f'{html.escape(label)} (commanded)</title></polygon>'
                     f'<text class="wp-label" x="{px + 9:.1f}" y="{py - 6:.1f}">'
                     f'{html.escape(label)}</text>')
    parts.append("</svg>")
    return "\n".join(parts)


def trajectory_html(traj: Trajectory, summary: list[tuple[str, str]] | None = None
                    ) -> str:
    """The HTML page of a trajectory (module docstring)."""
    t_d, p_d = dense_rtn(traj)
    nodes = traj.rtn_m
    t_n = traj.t_s
    dv = traj.dv_rtn_mps
    r_koz = float(traj.scenario.r_koz_m)
    wp = set(traj.waypoint_nodes)
    wp_nodes, wp_pos, wp_beh = waypoint_rtn(traj)  # commanded positions Psi(t_jk) w_k
    labels = [f"w{k + 1} {b}" for k, b in enumerate(wp_beh)]
    wp_rng = np.linalg.norm(wp_pos, axis=1) if len(wp_pos) else np.zeros(0)

    def marks(ix: int, iy: int) -> list[tuple[float, float, str]]:
        return [(float(p[ix]), float(p[iy]), lab) for p, lab in zip(wp_pos, labels,
                                                                     strict=True)]
    rng_n = np.linalg.norm(nodes, axis=1)
    tips = []
    for j in range(len(t_n)):
        dvj = float(np.linalg.norm(dv[j])) if j < len(dv) else 0.0
        tips.append(f"node {j}, t = {t_n[j]:.0f} s ({t_n[j] / 3600:.2f} h)\n"
                    f"RTN = ({nodes[j, 0]:.1f}, {nodes[j, 1]:.1f}, {nodes[j, 2]:.1f}) m\n"
                    f"range = {rng_n[j]:.1f} m, |dv| = {dvj * 1000:.3f} mm/s"
                    + ("\nwaypoint" if j in wp else ""))
    panels = [
        _panel(*_PANELS[0], p_d[:, [1, 0]], nodes[:, [1, 0]], tips, wp, r_koz,
               "plane-equal", marks(1, 0)),
        _panel(*_PANELS[1], p_d[:, [1, 2]], nodes[:, [1, 2]], tips, wp, r_koz,
               "plane-equal", marks(1, 2)),
        _panel(*_PANELS[2], p_d[:, [2, 0]], nodes[:, [2, 0]], tips, wp, r_koz,
               "plane-equal", marks(2, 0)),
        _panel(*_PANELS[3], np.column_stack([t_d / 3600, np.linalg.norm(p_d, axis=1)]),
               np.column_stack([t_n / 3600, rng_n]), tips, wp, r_koz, "range",
               [(float(t_n[j]) / 3600, float(r), lab)
                for j, r, lab in zip(wp_nodes, wp_rng, labels, strict=True)]),
    ]
    rows = "".join(f"<tr><th>{html.escape(k)}</th><td>{html.escape(v)}</td></tr>"
                   for k, v in (summary or []))
    title = f"{traj.scenario.mission or 'trajectory'}: {traj.status}"
    if traj.status not in RESULT_STATUSES:
        title += " (NOT CONVERGED: the drawn trajectory is not a solution)"
    return (f"<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>"
            f"{html.escape(title)}</title><style>{_CSS}</style></head><body>"
            f"<h2>{html.escape(title)}</h2><p>Hover a node for its state; red: keep-out "
            f"zone (r = {r_koz:g} m); orange diamonds: waypoints at their commanded "
            f"positions; green: start.</p>"
            f"<div class=\"grid\">{''.join(panels)}</div><table>{rows}</table>"
            f"</body></html>\n")

