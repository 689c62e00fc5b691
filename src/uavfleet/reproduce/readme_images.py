"""The README's pictures of the paper simulation (``make images``,
``python -m uavfleet.reproduce docs/images``)."""

from __future__ import annotations

import os
from pathlib import Path

from uavfleet.reproduce.constants import SIMULATION
from uavfleet.reproduce.facts import snapshot_plan
from uavfleet.reproduce.figures import _caption_snapshots
from uavfleet.reproduce.planners import FIG3_GOAL, FIG3_START
from uavfleet.reproduce.runs import _spec, find_scenario_dir, prepare_out

README_IMAGE_SIZE = (900, 700)
README_FIG3_SIZE = (1200, 640)
FIXED_WING_PANEL_SIZE = (640, 600)
FIXED_WING_CASE = (3, 5, 10, 0, 2)
"""The README's fixed-wing mission (UAVs, tasks, obstacles, pop-ups, seed): the flyable
test sweep's dense case (``tests/test_sim_flyable.py``, 15 m/s, 15 deg/s, obstacle size
40 m), a seed where polylines cut the margin."""


def write_readme_images(
    out: str | os.PathLike[str] = "docs/images",
    *,
    scenario_dir: str | os.PathLike[str] | None = None,
) -> list[Path]:
    """Regenerate the README's pictures of the paper simulation in ``out``:
    ``paper_simulation.png`` (the map at the end), ``paper_simulation_frame.png`` (one
    animation frame half-way through), ``paper_simulation_snapshots.png`` (Fig. 5) and
    ``paper_planning_candidates.png`` (Fig. 3: the paper's path planner beside the exact
    one, :data:`~uavfleet.reproduce.planners.FIG3_START` to ``FIG3_GOAL``)."""
    from uavfleet import api
    from uavfleet.viz.animate import save_frame_png
    from uavfleet.viz.candidates import save_candidates_png
    from uavfleet.viz.mission_map import save_mission_png, snapshots_figure

    root = prepare_out(out)
    src = Path(scenario_dir) if scenario_dir is not None else find_scenario_dir()
    scenario = api.load_scenario(src / _spec(SIMULATION).file)
    trace = api.simulate(scenario)
    paths = [
        save_mission_png(trace, root / "paper_simulation.png", size_px=README_IMAGE_SIZE),
        save_frame_png(
            trace,
            root / "paper_simulation_frame.png",
            float(trace.times[0] + 0.5 * (trace.times[-1] - trace.times[0])),
            size_px=README_IMAGE_SIZE,
        ),
    ]
    times, paper_times = snapshot_plan(trace)
    fig = snapshots_figure(trace, times)
    _caption_snapshots(fig, times, paper_times, trace, 11)
    snap = root / "paper_simulation_snapshots.png"
    fig.savefig(snap, dpi=100, format="png")
    paths.append(snap)
    fig3, _ = save_candidates_png(
        scenario,
        root / "paper_planning_candidates.png",
        FIG3_START,
        FIG3_GOAL,
        size_px=README_FIG3_SIZE,
    )
    paths.append(fig3)
    paths.append(write_fixed_wing_image(root / "fixed_wing_flyable.png"))
    for p in paths:
        _shrink_png(p)
    return paths


def write_fixed_wing_image(path: str | os.PathLike[str]) -> Path:
    """``fixed_wing_flyable.png``: one dense fixed-wing mission (:data:`FIXED_WING_CASE`,
    turn radius 57 m) flown with polylines (left, ``planning.flyable: false``) and with
    flyable plans (right), the two mission maps side by side (shrunk like the others)."""
    from dataclasses import replace

    from PIL import Image

    from uavfleet import api
    from uavfleet.scenario.generate import generate_scenario
    from uavfleet.viz.mission_map import save_mission_png
    from uavfleet.world import SimConfig

    out = Path(path)
    s = generate_scenario(
        *FIXED_WING_CASE,
        speed_mps=15.0,
        max_turn_rate_dps=15.0,
        obstacle_size_m=40.0,
        sim=SimConfig(t_max_s=600.0),
    )
    panels = []
    for flyable in (False, True):
        name = "flyable plans" if flyable else "polylines"
        run = replace(s, name=f"{name}", planning=replace(s.planning, flyable=flyable))
        panel = out.with_name(f"{out.stem}_{int(flyable)}.png")
        save_mission_png(api.simulate(run), panel, size_px=FIXED_WING_PANEL_SIZE)
        panels.append(panel)
    w, h = FIXED_WING_PANEL_SIZE
    both = Image.new("RGB", (2 * w, h), "white")
    for i, panel in enumerate(panels):
        with Image.open(panel) as im:
            both.paste(im.convert("RGB"), (i * w, 0))
        panel.unlink()
    both.save(out, format="PNG")
    _shrink_png(out)
    return out


def _shrink_png(path: Path, colours: int = 256) -> None:
    """Re-save a PNG with an adaptive palette of ``colours`` (flat plots lose nothing
    visible; the file shrinks to about a half). Deterministic."""
    from PIL import Image

    with Image.open(path) as im:
        pal = im.convert("RGB").quantize(
            colors=colours, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE
        )
    pal.save(path, format="PNG", optimize=True)
