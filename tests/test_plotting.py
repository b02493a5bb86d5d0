"""Trajectory figures that do not mislead: equal axis scales in the position panels,
waypoint markers at the commanded positions Psi(t_jk) w_k labelled with their behaviour
(also in an infeasible run, where the drawn orbit does not reach them), impulses only above
the stated threshold and sized by |dv|, and the status in the title."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from matplotlib.collections import PathCollection  # noqa: E402

from intentguide.astro.stm import rtn_map  # noqa: E402
from intentguide.cli.dynamics import propagate_trajectory  # noqa: E402
from intentguide.metrics.trajectory import solution_trajectory  # noqa: E402
from intentguide.plotting import (  # noqa: E402
    IMPULSE_VISIBLE_MPS,
    plot_trajectory,
    trajectory_figure,
)
from intentguide.scenario.context import chief_elements  # noqa: E402
from intentguide.scenario.heuristics import heuristic_plan, heuristic_waypoints  # noqa: E402
from intentguide.scenario.inputs import load_scenario  # noqa: E402
from intentguide.schemas import Waypoints, dump  # noqa: E402
from intentguide.scp.api import solve  # noqa: E402
from intentguide.scp.trajectory import Trajectory  # noqa: E402


@pytest.fixture(scope="module")
def runs() -> dict[str, Trajectory]:
    """A converged SCP run and an infeasible one (waypoint 2 pinned 1.4 m from the chief)."""
    sc = load_scenario("default")
    rng = np.random.default_rng([0, 0, 1])
    plan = heuristic_plan(sc, rng)
    wps = heuristic_waypoints(sc, plan, rng)
    conv = solution_trajectory(solve(sc, wps, plan))
    d = dump(wps)
    d["waypoints"][1]["roe_m"] = [0.0, 0.0, 0.0, 1.0, 0.0, 1.0]
    inf = solution_trajectory(solve(sc, Waypoints.model_validate(d), plan))
    assert (conv.status, inf.status) == ("converged", "infeasible")
    return {"converged": conv, "infeasible": inf}


@pytest.fixture
def figure():
    figs = []

    def make(traj):
        fig = trajectory_figure(traj)
        figs.append(fig)
        return fig

    yield make
    for f in figs:
        plt.close(f)


def _commanded(traj) -> tuple[list[int], np.ndarray]:
    """Psi(t_jk) w_k from the D'Amico map, computed here from the trajectory's fields."""
    from intentguide.schemas import Scenario, parse_model

    chief = chief_elements(parse_model(traj.to_json()["scenario"], Scenario, "s"))
    wps = traj.to_json()["waypoints"]["waypoints"]
    nodes = list(np.cumsum([w["steps"] for w in wps]))
    t = np.asarray(traj.to_json()["t_s"])[nodes]
    pos = np.stack([rtn_map(chief, float(tk))[:3] @ np.asarray(w["roe_m"])
                    for tk, w in zip(t, wps, strict=True)])
    return nodes, pos


PANELS = ((1, 0), (1, 2), (2, 0))  # (x, y) RTN indices of R-T, N-T, R-N


@pytest.mark.parametrize("which", ["converged", "infeasible"])
def test_position_panels_have_equal_scales(runs, figure, which):
    fig = figure(runs[which])
    fig.canvas.draw()
    for ax in fig.axes[:3]:
        assert ax.get_aspect() == 1.0
        px = ax.transData.transform([[0.0, 0.0], [1.0, 1.0]])
        dx, dy = np.abs(px[1] - px[0])
        assert dx == pytest.approx(dy, rel=1e-6), ax.get_title()


@pytest.mark.parametrize("which", ["converged", "infeasible"])
def test_waypoint_markers_at_commanded_positions(runs, figure, which):
    traj = runs[which]
    fig = figure(traj)
    nodes, want = _commanded(traj)
    rtn = np.asarray(traj.to_json()["rtn_m"])
    if which == "converged":  # the SCP reaches w_k at j_k: the solver's own RTN agrees
        np.testing.assert_allclose(rtn[nodes], want, atol=1e-6)
    else:  # the free-drift orbit of the infeasible run does not pass through w_2
        assert np.linalg.norm(rtn[nodes[1]] - want[1]) > 10.0
    behaviours = [w["behavior"] for w in traj.to_json()["waypoints"]["waypoints"]]
    for ax, (ix, iy) in zip(fig.axes[:3], PANELS, strict=True):
        (line,) = [ln for ln in ax.get_lines() if ln.get_gid() == "waypoints"]
        np.testing.assert_allclose(line.get_xdata(), want[:, ix], atol=1e-9)
        np.testing.assert_allclose(line.get_ydata(), want[:, iy], atol=1e-9)
        texts = [t.get_text() for t in ax.texts]
        for k, b in enumerate(behaviours):
            assert f"w{k + 1} {b}" in texts
        start = [ln for ln in ax.get_lines() if ln.get_label().startswith("start")]
        assert start[0].get_xdata()[0] == rtn[0, ix]
        assert len(ax.patches) >= 1  # the keep-out sphere
        arrows = [t for t in ax.texts if t.arrow_patch is not None and not t.get_text()]
        assert len(arrows) >= 2 * len(behaviours)  # direction of motion on each segment


def test_title_marks_the_status(runs, figure):
    conv = figure(runs["converged"])._suptitle.get_text()
    inf = figure(runs["infeasible"])._suptitle.get_text()
    assert "converged" in conv and "fuel" in conv and "NOT CONVERGED" not in conv
    assert "NOT CONVERGED" in inf and "infeasible" in inf and "fuel" not in inf


def test_segments_labelled_by_behaviour(runs, figure):
    fig = figure(runs["converged"])
    labels = [ln.get_label() for ln in fig.axes[0].get_lines()]
    for k, w in enumerate(runs["converged"].waypoints.waypoints):
        assert f"segment {k + 1}: {w.behavior}" in labels


def test_impulses_above_threshold_sized_by_magnitude(figure, tmp_path):
    sc = load_scenario("default")
    dv = np.zeros((6, 3))
    dv[1, 1] = 0.3 * IMPULSE_VISIBLE_MPS   # not drawn
    dv[2, 0] = 0.01
    dv[4, 2] = 0.02
    traj = propagate_trajectory(sc, 6, dv)
    fig = figure(traj)
    for ax in fig.axes[:3]:
        (imp,) = [c for c in ax.collections if isinstance(c, PathCollection)
                  and c.get_label().startswith("impulses")]
        assert len(imp.get_offsets()) == 2
        sizes = imp.get_sizes()
        assert sizes[1] > sizes[0]
        assert f">= {IMPULSE_VISIBLE_MPS * 1e3:g} mm/s" in imp.get_label()
        assert "1 smaller not drawn" in imp.get_label()
    png = plot_trajectory(traj, tmp_path / "p.png")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize("which", ["converged", "infeasible"])
def test_html_view_equal_scales_and_status(runs, which):
    """The HTML view (pipeline.html): keep-out circles are circles in the three position
    panels, and a non-converged run says so in its title."""
    import re

    from intentguide.pipeline.html import trajectory_html

    page = trajectory_html(runs[which])
    koz = re.findall(r'<ellipse class="koz" [^>]*rx="([\d.]+)" ry="([\d.]+)"', page)
    assert len(koz) == 3
    for rx, ry in koz:
        assert rx == ry
    title = re.search(r"<title>(.*?)</title>", page).group(1)
    assert ("NOT CONVERGED" in title) == (which == "infeasible")


@pytest.mark.parametrize("which", ["converged", "infeasible"])
def test_html_view_marks_commanded_waypoints(runs, which):
    """The HTML view draws each waypoint once per panel as a labelled diamond at its
    commanded position (not as a trajectory node), in the infeasible run too."""
    import re

    from intentguide.pipeline.html import trajectory_html

    traj = runs[which]
    page = trajectory_html(traj)
    labels = [f"w{k + 1} {w.behavior}" for k, w in enumerate(traj.waypoints.waypoints)]
    marks = re.findall(r'<polygon class="wp" points="[^"]*"><title>(.*?) \(commanded\)', page)
    assert marks == labels * 4  # R-T, N-T, R-N and range panels
    assert 'class="node wp"' not in page


def test_an_ellipsoid_zone_is_drawn_as_the_ellipsoid(runs, figure):
    """With `koz_semi_axes_rtn_m` the zone in force is the ellipsoid: its section in each
    projection, and on the range panel its smallest and largest semi-axis (not r_koz)."""
    from dataclasses import replace

    from matplotlib.patches import Ellipse

    traj = runs["converged"]
    ell = replace(traj, scenario=traj.scenario.model_copy(
        update={"koz_semi_axes_rtn_m": [25.0, 45.0, 25.0]}))
    axs = figure(ell).axes
    for ax, (ix, iy) in zip(axs[:3], ((1, 0), (1, 2), (2, 0)), strict=True):
        (patch,) = [p for p in ax.patches if isinstance(p, Ellipse)]
        semi = (25.0, 45.0, 25.0)
        assert (patch.width, patch.height) == (2 * semi[ix], 2 * semi[iy])
    lines = [ln.get_ydata()[0] for ln in axs[3].get_lines() if ln.get_color() == "tab:red"]
    assert sorted(lines) == [25.0, 45.0]
