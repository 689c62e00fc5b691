"""Mission map and snapshots: files, sizes, and that things are drawn where they are."""

from __future__ import annotations

import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from PIL import Image
from shapely.geometry import Polygon

from uavfleet.errors import InputError, MissingExtraError
from uavfleet.viz._common import (
    OBSTACLE_FACE,
    TASK_DONE,
    TraceView,
    new_figure,
    swept_polygon,
)
from uavfleet.viz.mission_map import (
    mission_figure,
    plot_mission,
    save_mission_png,
    save_snapshots,
    snapshot_times,
)
from uavfleet.viz.pixels import near_colour, pixel_of, render_rgb
from uavfleet.viz.synthetic import crowded_trace, synthetic_trace
from uavfleet.world import PopUp


@pytest.fixture(scope="module")
def trace():
    return synthetic_trace()


def non_blank(path) -> None:
    img = np.asarray(Image.open(path).convert("RGB")).astype(int)
    not_white = (img.min(axis=-1) < 235).mean()
    assert not_white > 0.02, f"{path} looks blank ({not_white:.3%} non-white)"
    assert len(np.unique(img.reshape(-1, 3), axis=0)) > 20


def fraction_near(img, ax, points, colour, tol=40, radius=1) -> float:
    h = img.shape[0]
    hits = [near_colour(img, *pixel_of(ax, x, y, h), colour, tol, radius) for x, y in points]
    return float(np.mean(hits))


def test_png_has_requested_size_and_content(trace, tmp_path):
    out = save_mission_png(trace, tmp_path / "m.png", t_s=70.0)
    assert out.is_file()
    with Image.open(out) as im:
        assert im.size == (1200, 900)
    non_blank(out)
    out2 = save_mission_png(trace, tmp_path / "small.png", size_px=(640, 480))
    with Image.open(out2) as im:
        assert im.size == (640, 480)


def test_golden_obstacle_tracks_popups_tasks_at_their_coordinates(trace):
    fig = mission_figure(trace, t_s=70.0)
    ax = fig.axes[0]
    img = render_rgb(fig)
    h = img.shape[0]
    view = TraceView(trace)
    # the obstacle's interior is filled, free space is white
    assert near_colour(img, *pixel_of(ax, 47.5, 37.5, h), OBSTACLE_FACE, tol=8, radius=0)
    assert near_colour(img, *pixel_of(ax, 23.0, 43.0, h), "#ffffff", tol=5, radius=0)
    # uav1 flew along y = 10 from x = 5 to 60 (then toward t3); skip the task markers
    xs = [x for x in np.linspace(6, 58, 60) if abs(x - 30) > 2.5 and abs(x - 60) > 2.5]
    assert fraction_near(img, ax, [(x, 10.0) for x in xs], view.colours["uav1"]) > 0.95
    # ... and nowhere near y = 20 on that stretch
    assert fraction_near(img, ax, [(x, 20.0) for x in xs], view.colours["uav1"]) == 0.0
    # uav2 flew north along x = 35
    ys = [y for y in np.linspace(27, 53, 40)]
    assert fraction_near(img, ax, [(35.0, y) for y in ys], view.colours["uav2"]) > 0.95
    # uav1's current plan (58, 10) -> (90, 20) is dashed: a good share of it is drawn
    plan = view.plan_at("uav1", 70.0)
    assert plan is not None
    (x0, y0), (x1, y1) = plan.points[0], plan.points[-1]
    seg = [(x0 + f * (x1 - x0), y0 + f * (y1 - y0)) for f in np.linspace(0.55, 0.9, 40)]
    assert 0.3 < fraction_near(img, ax, seg, view.colours["uav1"], radius=1) < 1.0
    # task t1 is done (green), the lost uav3 is marked at its last position in its colour
    assert near_colour(img, *pixel_of(ax, 30.0, 10.0, h), TASK_DONE, tol=30)
    last = view.last_position("uav3", 70.0)
    assert last is not None
    assert near_colour(img, *pixel_of(ax, *last, h), view.colours["uav3"], tol=30, radius=2)
    # the static pop-up 'wall' (appeared at 60 s) is drawn red; the moving 'threat' is at
    # its position at 70 s (moved 10 m east) with a pale trail behind it
    r, g, b = img[pixel_of(ax, 73.0, 56.0, h)].astype(int)
    assert r > 180 and g < 130 and b < 130
    r, g, b = img[pixel_of(ax, 23.0, 63.0, h)].astype(int)
    assert r > 180 and g < 130 and b < 130
    r, g, b = img[pixel_of(ax, 12.0, 63.0, h)].astype(int)
    assert r > 220 and 150 < g < 235 and 150 < b < 235


def test_nothing_before_it_happens(trace):
    fig = mission_figure(trace, t_s=10.0)
    ax = fig.axes[0]
    img = render_rgb(fig)
    h = img.shape[0]
    view = TraceView(trace)
    # the wall has not appeared yet, the threat neither; t1 is still open (white centre)
    assert near_colour(img, *pixel_of(ax, 73.0, 56.0, h), "#ffffff", tol=5, radius=0)
    assert near_colour(img, *pixel_of(ax, 13.0, 63.0, h), "#ffffff", tol=5, radius=0)
    assert not near_colour(img, *pixel_of(ax, 30.0, 10.0, h), TASK_DONE, tol=30)
    # uav1 has flown 10 m: track until x = 15, none beyond
    assert (
        fraction_near(img, ax, [(x, 10.0) for x in np.linspace(6, 12, 10)], view.colours["uav1"])
        == 1.0
    )
    assert "t = 10.0 s" in ax.get_title()


def test_snapshots_grid(trace, tmp_path):
    times = (10.0, 40.0, 70.0, 90.0)
    out = save_snapshots(trace, tmp_path / "snap.png", times=times, panel_px=(500, 400))
    with Image.open(out) as im:
        assert im.size == (500 * 2 + 160, 400 * 2)
    non_blank(out)
    # paper times fall outside this 90 s mission: four spread times replace them
    spread = snapshot_times(trace)
    assert len(spread) == 4 and spread[-1] == pytest.approx(90.0)
    assert snapshot_times(trace, times) == list(times)
    with pytest.raises(InputError, match="times"):
        save_snapshots(trace, tmp_path / "none.png", times=())


def test_plot_on_given_axes_defaults_to_the_end(trace):
    fig = new_figure((800, 600))
    ax = fig.add_subplot(1, 1, 1)
    assert plot_mission(trace, ax=ax) is ax
    assert f"t = {trace.times[-1]:.1f} s" in ax.get_title()
    assert ax.get_aspect() == 1.0
    assert "[m]" in ax.get_xlabel() and "[m]" in ax.get_ylabel()


def test_readable_at_50_uavs_1000_tasks():
    tr = crowded_trace(50, 1000)
    fig = mission_figure(tr, t_s=100.0)
    ax = fig.axes[0]
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert len(labels) <= 12
    assert not any(lbl == "uav17" for lbl in labels)
    assert not [c for c in ax.texts if c.get_visible()]  # no task numbers piled up
    tracks = [ln for ln in ax.get_lines() if ln.get_linestyle() == "-" and len(ln.get_xdata()) > 10]
    assert len(tracks) >= 45
    assert all(ln.get_linewidth() < 1.0 for ln in tracks)
    markers = [ln for ln in ax.get_lines() if ln.get_marker() == "o"]
    assert markers and all(ln.get_markersize() <= 4.0 for ln in markers)


def test_empty_trace_is_a_clear_error(trace):
    from dataclasses import replace

    empty = replace(
        trace, times=np.zeros(0), states=np.zeros((0, 3, 4)), alive=np.zeros((0, 3), bool)
    )
    with pytest.raises(InputError, match="times"):
        mission_figure(empty)


def test_missing_matplotlib_names_the_extra(trace, monkeypatch):
    monkeypatch.setitem(sys.modules, "matplotlib", None)
    with pytest.raises(MissingExtraError, match=r"uavfleet\[viz\]"):
        mission_figure(trace)


@settings(max_examples=60, deadline=None)
@given(
    vx=st.floats(-3, 3),
    vy=st.floats(-3, 3),
    dt=st.floats(0.0, 50.0),
    f=st.floats(0.0, 1.0),
)
def test_swept_trail_covers_every_intermediate_position(vx, vy, dt, f):
    pu = PopUp("p", ((0.0, 0.0), (4.0, 0.0), (2.0, 3.0), (1.0, 1.0)), 5.0, (vx, vy))
    sweep = swept_polygon(pu, 5.0 + dt)
    mid = Polygon(pu.polygon_at(5.0 + f * dt))
    assert sweep.buffer(1e-6).contains(mid)
    # and it is no bigger than the hull of the two end positions
    hull = Polygon(pu.polygon_at(5.0)).union(Polygon(pu.polygon_at(5.0 + dt))).convex_hull
    assert sweep.area <= hull.area + 1e-6


def test_popup_pale_until_sensed(trace):
    from dataclasses import replace

    from uavfleet.sim import events as ev
    from uavfleet.sim.trace import TraceEvent

    seen = TraceEvent(65.0, ev.OBSTACLE_DETECTED, {"obstacle": "wall", "uav": "uav2"})
    tr = replace(trace, events=tuple(sorted((*trace.events, seen), key=lambda e: e.t_s)))
    assert TraceView(tr).sensed("wall", 64.0) is False
    assert TraceView(tr).sensed("wall", 65.0) is True
    assert TraceView(trace).sensed("wall", 61.0) is True  # no detections recorded at all

    def colour_at(t):
        fig = mission_figure(tr, t_s=t)
        img = render_rgb(fig)
        # average over a small patch: the hatch lines are thin
        r, c = pixel_of(fig.axes[0], 73.0, 56.0, img.shape[0])
        return img[r - 4 : r + 5, c - 4 : c + 5].reshape(-1, 3).mean(axis=0)

    pale, known = colour_at(62.0), colour_at(70.0)
    assert pale[1] > known[1] + 60  # much lighter (more green/blue) before it is sensed
    assert known[0] > 180 and known[1] < 130
