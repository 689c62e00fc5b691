"""Mission simulation speed: simulated seconds per wall second at 3, 10 and 50 UAVs.

Seeded generated missions (buildings, no-fly zones, pop-ups, moving threats), the default
stack (negotiation, intersection planner, potential field). Each row simulates up to
``T_MAX`` seconds of mission (or until it completes) and reports the speed-up over real
time, the median wall time per tick and the share spent in each layer.

Run: ``make bench`` or ``.venv/bin/python benchmarks/simulation.py``.
"""

from __future__ import annotations

import dataclasses
import time

from uavfleet import api
from uavfleet.scenario.generate import generate_scenario
from uavfleet.sim import components

CASES = [(3, 10, 10, 2), (10, 40, 30, 5), (50, 200, 80, 10)]
T_MAX = 120.0


class Timed:
    """Wraps a component and adds up the wall time of one method."""

    def __init__(self, inner: object, method: str) -> None:
        self.inner, self.method, self.total = inner, method, 0.0

    def __getattr__(self, name: str) -> object:
        attr = getattr(self.inner, name)
        if name != self.method:
            return attr

        def timed(*a: object, **k: object) -> object:
            t0 = time.perf_counter()
            try:
                return attr(*a, **k)
            finally:
                self.total += time.perf_counter() - t0

        return timed


def main() -> None:
    print(
        f"{'UAVs':>5} {'tasks':>5} {'obst':>5} {'sim s':>7} {'wall s':>7} {'sim/wall':>9} "
        f"{'tick ms':>8} {'avoid %':>8} {'plan %':>7} {'assign %':>9} {'done':>6}"
    )
    for n_uav, n_task, n_obs, n_pop in CASES:
        s = generate_scenario(n_uav, n_task, n_obs, n_pop, seed=1)
        s = dataclasses.replace(s, sim=dataclasses.replace(s.sim, t_max_s=T_MAX))
        parts = components.build(s, seed=1)
        avoid = Timed(parts.avoider, "command")
        plan = Timed(parts.planner, "plan")
        assign = Timed(parts.assigner, "assign")
        sim = api.simulator(
            s,
            seed=1,
            components=parts.replace(planner=plan, assigner=assign, avoider=avoid),  # type: ignore[arg-type]
        )
        t0 = time.perf_counter()
        tr = sim.run()
        wall = time.perf_counter() - t0
        sim_s = float(tr.times[-1])
        ticks = max(1, len(tr.times) - 1)
        summ = tr.summary
        print(
            f"{n_uav:>5} {n_task:>5} {n_obs:>5} {sim_s:>7.1f} {wall:>7.2f} {sim_s / wall:>9.1f} "
            f"{1e3 * wall / ticks:>8.2f} {100 * avoid.total / wall:>8.1f} "
            f"{100 * plan.total / wall:>7.1f} {100 * assign.total / wall:>9.1f} "
            f"{summ['tasks_completed']:>3}/{summ['tasks_total']:<3}"
        )


if __name__ == "__main__":
    main()
