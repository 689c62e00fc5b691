"""A still mission map outlines each moving pop-up where it was when each UAV came closest
(checked against a brute-force search of the trace), so a track it crossed earlier does not
read as an intrusion."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from shapely.geometry import Point

from uavfleet import api
from uavfleet.viz._common import TraceView
from uavfleet.viz.mission_map import plot_mission, popup_encounters

pytest.importorskip("matplotlib")

SCEN = Path(__file__).resolve().parent.parent / "scenarios" / "paper_flight_popups.yaml"


@pytest.fixture(scope="module")
def trace():  # type: ignore[no-untyped-def]
    return api.simulate(api.load_scenario(SCEN), seed=1)


def test_encounters_equal_a_brute_force_search(trace) -> None:  # type: ignore[no-untyped-def]
    view = TraceView(trace)
    t_end = float(trace.times[-1])
    got = popup_encounters(view, t_end)
    moving = [p for p in view.popups if p.moving]
    assert moving and len(got) == len(moving) * len(trace.uav_ids)
    for pid, uid, tc, dist in got:
        pu = next(p for p in moving if p.id == pid)
        j = trace.uav_ids.index(uid)
        best = min(
            (pu.shape_at(float(t)).distance(Point(trace.states[k, j, :2])), float(t))
            for k, t in enumerate(trace.times)
            if t >= pu.appears_s and trace.alive[k, j] and np.all(np.isfinite(trace.states[k, j]))
        )
        assert tc == pytest.approx(best[1])
        assert dist == pytest.approx(best[0], abs=1e-9)


def test_the_map_outlines_the_pop_up_where_nearby_uavs_met_it(trace) -> None:  # type: ignore[no-untyped-def]
    ax = plot_mission(trace)
    drawn = {
        p.get_gid(): p for p in ax.patches if (p.get_gid() or "").startswith("popup-encounter:")
    }
    view = TraceView(trace)
    sc = trace.scenario
    near = max(sc.sim.sensor_range_m, 3 * sc.margin_m)
    met: dict[tuple[str, float], list[str]] = {}
    for pid, uid, tc, d in popup_encounters(view, float(trace.times[-1])):
        if d <= near:
            met.setdefault((pid, tc), []).append(uid)
    assert met  # the shipped pop-up flight has a moving threat a UAV passes near
    assert set(drawn) == {f"popup-encounter:{p}:{','.join(u)}:{t:.3f}" for (p, t), u in met.items()}
    by_id = {p.id: p for p in view.popups}
    for (pid, tc), uids in met.items():
        patch = drawn[f"popup-encounter:{pid}:{','.join(uids)}:{tc:.3f}"]
        want = np.array(by_id[pid].polygon_at(tc))
        assert np.allclose(patch.get_path().vertices[: len(want)], want)
