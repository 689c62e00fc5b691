"""Mission animation: GIF frames, sizes, content where it belongs, progress, formats."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from uavfleet.errors import InputError
from uavfleet.viz._common import OBSTACLE_FACE, TraceView
from uavfleet.viz.animate import MissionFrames, animate_mission, ffmpeg_available, frame_times
from uavfleet.viz.pixels import near_colour, pixel_of
from uavfleet.viz.synthetic import synthetic_trace

SIZE = (480, 360)


@pytest.fixture(scope="module")
def trace():
    return synthetic_trace()


@pytest.fixture(scope="module")
def gif(trace, tmp_path_factory):
    calls: list[tuple[int, int]] = []
    out = tmp_path_factory.mktemp("anim") / "mission.gif"
    animate_mission(
        trace, out, fps=5, max_frames=6, size_px=SIZE, progress=lambda i, n: calls.append((i, n))
    )
    return out, calls


def frames_of(path):
    with Image.open(path) as im:
        out = []
        for k in range(im.n_frames):
            im.seek(k)
            out.append(np.asarray(im.convert("RGB")).astype(int))
        return out


def test_frame_times_subsample_the_mission(trace):
    ft = frame_times(trace, fps=10)
    assert ft[0] == trace.times[0] and ft[-1] == trace.times[-1]
    assert len(ft) == 150  # 90 s mission capped to 15 s of video at 10 fps
    assert np.all(np.diff(ft) > 0)
    assert len(frame_times(trace, fps=4, duration_s=5)) == 20
    assert len(frame_times(trace, fps=10, max_frames=7)) == 7
    assert len(frame_times(trace, fps=1000, duration_s=100)) == len(trace.times)
    with pytest.raises(InputError, match="fps"):
        frame_times(trace, fps=0)
    with pytest.raises(InputError, match="duration_s"):
        frame_times(trace, duration_s=-1)


def test_gif_frames_size_and_progress(gif):
    path, calls = gif
    assert path.is_file()
    with Image.open(path) as im:
        assert im.format == "GIF"
        assert im.size == SIZE
        assert im.n_frames == 6
    assert calls == [(i, 6) for i in range(1, 7)]
    frames = frames_of(path)
    # frames move: the first and last differ, and none is blank
    assert np.abs(frames[0] - frames[-1]).sum() > 0
    for f in frames:
        assert (f.min(axis=-1) < 235).mean() > 0.02


def test_gif_golden_obstacle_and_track_in_last_frame(trace, gif):
    path, _ = gif
    last = frames_of(path)[-1].astype(np.uint8)
    fr = MissionFrames(trace, SIZE)  # the same layout the animation used
    fr.update(float(trace.times[-1]))
    fr.fig.canvas.draw()
    ax, h = fr.ax, SIZE[1]
    assert near_colour(last, *pixel_of(ax, 47.5, 37.5, h), OBSTACLE_FACE, tol=20, radius=0)
    colour = TraceView(trace).colours["uav1"]
    pts = [(x, 10.0) for x in np.linspace(8, 26, 12)]
    hits = [near_colour(last, *pixel_of(ax, x, y, h), colour, tol=40, radius=1) for x, y in pts]
    assert np.mean(hits) > 0.9
    # the 'wall' pop-up appears at 60 s: absent from the first frame, present in the last
    first = frames_of(path)[0].astype(np.uint8)
    r, g, _ = last[pixel_of(ax, 73.0, 56.0, h)].astype(int)
    assert r > 170 and g < 140
    assert near_colour(first, *pixel_of(ax, 73.0, 56.0, h), "#ffffff", tol=10, radius=0)


def test_bad_formats(trace, tmp_path):
    with pytest.raises(InputError, match="format"):
        animate_mission(trace, tmp_path / "x.avi", max_frames=2)
    if not ffmpeg_available():
        with pytest.raises(InputError, match="ffmpeg"):
            animate_mission(trace, tmp_path / "x.mp4", max_frames=2)
        assert not list(tmp_path.iterdir())


@pytest.mark.skipif(not ffmpeg_available(), reason="ffmpeg not installed: MP4 not testable")
def test_mp4(trace, tmp_path):
    out = animate_mission(trace, tmp_path / "m.mp4", max_frames=4, size_px=SIZE)
    assert out.stat().st_size > 1000
