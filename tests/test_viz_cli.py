"""`uavfleet animate` and `uavfleet report` on run directories, and the pictures of a real
simulated run (not a fabricated one)."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from uavfleet.cli import run
from uavfleet.sim.trace import write_run
from uavfleet.viz._common import OBSTACLE_FACE, TraceView
from uavfleet.viz.mission_map import mission_figure
from uavfleet.viz.pixels import near_colour, pixel_of, render_rgb
from uavfleet.viz.report import SECTIONS, report_sections
from uavfleet.viz.synthetic import synthetic_trace


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("run")
    write_run(synthetic_trace(), d)
    return d


@pytest.fixture(scope="module")
def real_run(tmp_path_factory):
    api = pytest.importorskip("uavfleet.api")
    from uavfleet.scenario.generate import generate_scenario

    scenario = generate_scenario(2, 3, 3, 2, seed=3)
    trace = api.simulate(scenario, seed=3)
    d = tmp_path_factory.mktemp("real")
    api.write_outputs(trace, d, picture=False)
    return d, trace


def test_help_texts(capsys):
    for cmd in ("animate", "report"):
        assert run([cmd, "--help"]) == 0
        out = capsys.readouterr().out
        assert "DIR" in out and "--quiet" in out
    assert "--fps" in (run(["animate", "--help"]), capsys.readouterr().out)[1]


def test_report_command(run_dir, capsys):
    assert run(["report", str(run_dir), "--quiet"]) == 0
    assert "report.html" in capsys.readouterr().out
    page = (run_dir / "report.html").read_text(encoding="utf-8")
    assert report_sections(page) == list(SECTIONS)


def test_animate_command(run_dir, tmp_path, capsys):
    out = tmp_path / "a.gif"
    code = run(["animate", str(run_dir), "--out", str(out), "--max-frames", "3"])
    assert code == 0
    captured = capsys.readouterr()
    assert "animating" in captured.err  # the progress bar's label
    with Image.open(out) as im:
        assert im.size == (800, 600) and im.n_frames == 3
    assert run(["animate", str(run_dir), "--max-frames", "2", "--size", "320x240", "--quiet"]) == 0
    with Image.open(run_dir / "animation.gif") as im:
        assert im.size == (320, 240)


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["report", "{missing}"], "no such run directory"),
        (["animate", "{missing}"], "no such run directory"),
        (["report", "{empty}"], "not a run directory"),
        (["animate", "{file}"], "not a directory"),
        (["animate", "{run}", "--size", "big"], "--size"),
        (["animate", "{run}", "--out", "{tmp}/x.avi"], "unsupported animation format"),
        (["animate", "{run}", "--fps", "0"], "fps"),
    ],
)
def test_bad_input_exits_2_with_a_message(args, message, run_dir, tmp_path, capsys):
    (tmp_path / "empty").mkdir()
    (tmp_path / "f.txt").write_text("x")
    subs = {
        "missing": str(tmp_path / "nope"),
        "empty": str(tmp_path / "empty"),
        "file": str(tmp_path / "f.txt"),
        "run": str(run_dir),
        "tmp": str(tmp_path),
    }
    argv = [a.format(**subs) for a in args]
    assert run(argv) == 2
    err = capsys.readouterr().err
    assert message in err
    assert "Traceback" not in err


def test_corrupt_run_dir_is_bad_input(tmp_path, capsys):
    (tmp_path / "trajectory.csv").write_text(
        "t_s,uav,x_m,y_m,heading_deg,speed_mps\n0,uav1,x,1,0,1\n"
    )
    assert run(["report", str(tmp_path)]) == 2
    assert "cannot read the run" in capsys.readouterr().err


def test_real_run_report_and_golden_map(real_run, capsys):
    d, trace = real_run
    assert run(["report", str(d), "--quiet"]) == 0
    capsys.readouterr()
    page = (d / "report.html").read_text(encoding="utf-8")
    assert report_sections(page) == list(SECTIONS)
    assert page.count("data:image/png;base64,") == 3
    # the real run's map: each obstacle filled where it is, each UAV's track where it flew
    fig = mission_figure(trace)
    ax = fig.axes[0]
    img = render_rgb(fig)
    h = img.shape[0]
    sc = trace.scenario
    for ob in sc.obstacles:
        p = ob.shape().buffer(-0.5).representative_point()
        assert near_colour(img, *pixel_of(ax, p.x, p.y, h), OBSTACLE_FACE, tol=10, radius=0), ob.id
    view = TraceView(trace)
    task_xy = np.array([t.position for t in sc.tasks])
    for j, uid in enumerate(trace.uav_ids):
        xy = trace.states[:, j, :2]
        xy = xy[np.isfinite(xy).all(axis=1)][::5]
        # leave out samples near a task marker, a UAV marker or another UAV's track
        others = np.concatenate(
            [trace.states[:, k, :2] for k in range(len(trace.uav_ids)) if k != j]
        )
        keep = []
        for x, y in xy:
            if np.min(np.hypot(*(task_xy - (x, y)).T)) < 4.0:
                continue
            if np.nanmin(np.hypot(*(others - (x, y)).T)) < 3.0:
                continue
            if np.hypot(x - xy[-1, 0], y - xy[-1, 1]) < 4.0:
                continue
            keep.append((x, y))
        assert len(keep) >= 5
        hits = [
            near_colour(img, *pixel_of(ax, x, y, h), view.colours[uid], radius=1) for x, y in keep
        ]
        assert np.mean(hits) > 0.9, uid
