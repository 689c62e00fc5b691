"""How the simulator scales: wall time per tick and per assignment event against the number
of UAVs, of tasks and of obstacles, printed and plotted (``docs/images/scaling.png``).

Each point is one seeded generated mission (``generate_scenario(uavs, tasks, obstacles,
10 pop-ups, seed=1)``, the default stack) simulated for ``T_S`` seconds of mission time.
Per tick: the mean time of a tick, everything but the assigner's and the planner's calls it
triggered (those are separate rows); per event: the median and the largest compute of
the ``AssignmentHeld`` events (negotiation and its cost queries, ms), to hold against the
tick (``sim.dt_s``, 100 ms): the paper's rule (e) is that assignment runs in real time.

The three sweeps vary one count from a base of 20 UAVs x 200 tasks x 40 obstacles.
Figures come from a shared 2-core host under heavy load: wall times there include waiting
for a core, so the plot shows process CPU time; compare points within one run.

Run: ``python benchmarks/scaling.py [--quick] [--out docs/images/scaling.png]``.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from pathlib import Path

from simulation import T_MAX, measure
from uavfleet import api
from uavfleet.scenario.generate import generate_scenario

ROOT = Path(__file__).resolve().parents[1]
T_S = 20.0
BASE = (20, 200, 40)
SWEEPS = {
    "UAVs": [5, 20, 50, 100, 200],
    "tasks": [50, 100, 200, 400],
    "obstacles": [10, 40, 80, 160],
}
QUICK = {"UAVs": [5, 20, 50], "tasks": [50, 200], "obstacles": [10, 40]}


def point(uavs: int, tasks: int, obstacles: int) -> dict[str, float]:
    import dataclasses

    s = generate_scenario(uavs, tasks, obstacles, 10, seed=1)
    s = dataclasses.replace(s, sim=dataclasses.replace(s.sim, t_max_s=min(T_S, T_MAX)))
    return measure(s)


def main(argv: Sequence[str] = ()) -> int:
    args = list(argv)
    out = Path(args[args.index("--out") + 1]) if "--out" in args else None
    sweeps = QUICK if "--quick" in args else SWEEPS
    api.simulate(generate_scenario(3, 10, 10, 2, seed=1), seed=1)  # compiled kernels loaded
    rows: dict[str, list[dict[str, float]]] = {}
    print("tick: ms per tick without the assignment events and plans (wall, CPU, CPU per UAV);")
    print("event: assignment compute per event, median/max ms (wall, CPU); dt = 100 ms")
    print(
        f"{'sweep':<10} {'UAVs':>5} {'tasks':>5} {'obst':>5} {'tick wall':>9} {'tick CPU':>8} "
        f"{'µs/UAV':>7} "
        f"{'event wall':>13} {'event CPU':>13} {'events':>6} {'x wall':>7} {'x CPU':>7}"
    )
    for axis, values in sweeps.items():
        rows[axis] = []
        for v in values:
            u, t, o = BASE
            if axis == "UAVs":
                u = v
            elif axis == "tasks":
                t = v
            else:
                o = v
            m = point(u, t, o)
            rows[axis].append(m)
            print(
                f"{axis:<10} {u:>5} {t:>5} {o:>5} {m['tick_ms']:>9.2f} {m['tick_cpu_ms']:>8.2f} "
                f"{m['tick_cpu_us_per_uav']:>7.0f} "
                f"{m['event_med_ms']:>6.1f}/{m['event_max_ms']:<6.1f} "
                f"{m['event_cpu_med_ms']:>6.1f}/{m['event_cpu_max_ms']:<6.1f} "
                f"{int(m['events']):>6} {m['speed_wall']:>7.1f} {m['speed_cpu']:>7.1f}"
            )
    if out is not None:
        plot(rows, out)
        print(f"wrote {out}")
    return 0


def plot(rows: dict[str, list[dict[str, float]]], out: Path) -> None:
    import matplotlib
    import matplotlib.ticker

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    key = {"UAVs": "uavs", "tasks": "tasks", "obstacles": "obstacles"}
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.6), constrained_layout=True)
    for ax, (axis, pts) in zip(axes, rows.items(), strict=True):
        x = [p[key[axis]] for p in pts]
        ax.plot(x, [p["tick_cpu_ms"] for p in pts], "o-", label="tick (without events)")
        ax.plot(x, [p["event_cpu_med_ms"] for p in pts], "s-", label="assignment event, median")
        ax.plot(x, [p["event_cpu_max_ms"] for p in pts], "^--", label="assignment event, max")
        ax.axhline(pts[0]["dt_ms"], color="grey", lw=0.8, ls=":", label="one tick of mission")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xticks(x)
        ax.set_xticklabels([str(int(v)) for v in x])
        ax.xaxis.set_minor_locator(matplotlib.ticker.NullLocator())
        ax.set_xlabel(axis)
        ax.set_ylabel("process CPU time (ms)")
        others = {"UAVs": "200 tasks, 40 obstacles", "tasks": "20 UAVs, 40 obstacles"}
        ax.set_title(others.get(axis, "20 UAVs, 200 tasks"), fontsize=9)
        ax.grid(True, which="both", alpha=0.3)
    axes[0].legend(fontsize=7, loc="upper left")
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
