"""A run keeps what its set-up built out of the collector's full passes (``gc.freeze``)
and gives it back at its end, also when it fails: nothing stays frozen across the runs
of a campaign, and the results do not depend on it."""

from __future__ import annotations

import gc

import pytest

from uavfleet import api
from uavfleet.assignment.base import AssignmentProblem, CostOracle
from uavfleet.scenario.generate import generate_scenario
from uavfleet.sim import components


class Watch:
    """The run's assigner, noting how many objects are frozen at each event."""

    def __init__(self, inner: object, fail: bool = False) -> None:
        self.inner, self.fail, self.frozen = inner, fail, []  # type: ignore[var-annotated]

    def __getattr__(self, name: str) -> object:
        return getattr(self.inner, name)

    def assign(self, problem: AssignmentProblem, costs: CostOracle) -> object:
        self.frozen.append(gc.get_freeze_count())
        if self.fail:
            raise RuntimeError("assigner failed")
        return self.inner.assign(problem, costs)  # type: ignore[attr-defined]


def test_frozen_during_the_run_and_given_back_after() -> None:
    s = generate_scenario(4, 8, 6, 1, seed=3)
    before = gc.get_freeze_count()
    parts = components.build(s, seed=1)
    watch = Watch(parts.assigner)
    tr = api.simulator(s, seed=1, components=parts.replace(assigner=watch)).run()  # type: ignore[arg-type]
    assert watch.frozen and min(watch.frozen) > before
    assert gc.get_freeze_count() == before
    assert tr.fingerprint() == api.simulate(s, seed=1).fingerprint()
    gc.disable()
    try:  # no collection at all: the same run
        assert api.simulate(s, seed=1).fingerprint() == tr.fingerprint()
    finally:
        gc.enable()


def test_given_back_when_the_run_fails() -> None:
    s = generate_scenario(3, 5, 4, 0, seed=2)
    before = gc.get_freeze_count()
    parts = components.build(s, seed=1)
    watch = Watch(parts.assigner, fail=True)
    sim = api.simulator(s, seed=1, components=parts.replace(assigner=watch))  # type: ignore[arg-type]
    with pytest.raises(RuntimeError, match="assigner failed"):
        sim.run()
    assert gc.get_freeze_count() == before
