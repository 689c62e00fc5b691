"""An imperfect world: wind, navigation noise, lossy late messages and missed detections,
each drawn from the run's seed through one tree of random generators.

Configuration (the scenario's ``environment:`` section; everything off by default)::

    environment:
      wind: {speed_mps: 5, from_deg: 270, gust_mps: 1.5, length_scale_m: 200}
      navigation: {position_sigma_m: 1.0, heading_sigma_deg: 2.0, correlation_s: 5}
      comms: {loss: 0.1, latency_s: 0.2}
      detection: {probability: 0.9}

Conventions: ``from_deg`` is where the wind blows **from**, in compass degrees (clockwise
from north), as a weather report gives it: ``from_deg: 270`` is a westerly, moving air
toward +x (east). Vectors returned here are east/north m/s in the local frame.

The models (pure, no simulator in them; the simulator asks them each tick):

- :class:`WindField`: steady wind plus turbulence per UAV, a first-order Gauss–Markov
  process per axis (the Dryden spectrum's horizontal form reduced to first order) with
  standard deviation ``gust_mps`` and correlation length ``length_scale_m`` flown at the
  UAV's airspeed, discretised exactly (no step-size bias).
- :class:`NavigationNoise`: what a UAV believes (position, heading) against the truth,
  Gauss–Markov errors with the given sigmas and correlation time (white when 0).
- :class:`LossyChannel`: messages dropped with probability ``loss`` and delivered after
  ``latency_s``, in send order for equal delivery times.
- :class:`Detector`: a sensing tick detects a pop-up in range with ``probability``.
- :class:`SeedTree`: one seed → independent named ``numpy.random.Generator``\\ s
  (``SeedSequence`` with a stable spawn key per name), so a draw does not depend on which
  UAV, process or worker asked first.
"""

from __future__ import annotations

import hashlib
import heapq
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, Generic, TypeVar

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]
M = TypeVar("M")


@dataclass(frozen=True)
class WindConfig:
    """``environment.wind``: steady ``speed_mps`` from ``from_deg`` (compass), turbulence
    of standard deviation ``gust_mps`` per horizontal axis, correlation length
    ``length_scale_m`` (m of flight)."""

    speed_mps: float = 0.0
    from_deg: float = 270.0
    gust_mps: float = 0.0
    length_scale_m: float = 200.0

    @property
    def enabled(self) -> bool:
        return self.speed_mps > 0.0 or self.gust_mps > 0.0

    @property
    def steady_mps(self) -> tuple[float, float]:
        """The steady wind as an east/north velocity (m/s): toward ``from_deg + 180``."""
        to = math.radians(self.from_deg + 180.0)
        return (self.speed_mps * math.sin(to), self.speed_mps * math.cos(to))


@dataclass(frozen=True)
class NavigationConfig:
    """``environment.navigation``: believed-minus-true position (m, per axis) and heading
    (deg) standard deviations; ``correlation_s`` 0 means a fresh error every tick."""

    position_sigma_m: float = 0.0
    heading_sigma_deg: float = 0.0
    correlation_s: float = 0.0

    @property
    def enabled(self) -> bool:
        return self.position_sigma_m > 0.0 or self.heading_sigma_deg > 0.0


@dataclass(frozen=True)
class CommsConfig:
    """``environment.comms``: the probability that one message is lost, and its delay (s)."""

    loss: float = 0.0
    latency_s: float = 0.0

    @property
    def enabled(self) -> bool:
        return self.loss > 0.0 or self.latency_s > 0.0


@dataclass(frozen=True)
class DetectionConfig:
    """``environment.detection``: the probability that a sensing tick detects a pop-up
    within sensor range."""

    probability: float = 1.0

    @property
    def enabled(self) -> bool:
        return self.probability < 1.0


@dataclass(frozen=True)
class EnvironmentConfig:
    """``environment:``: all disturbances, each off by default."""

    wind: WindConfig = field(default_factory=WindConfig)
    navigation: NavigationConfig = field(default_factory=NavigationConfig)
    comms: CommsConfig = field(default_factory=CommsConfig)
    detection: DetectionConfig = field(default_factory=DetectionConfig)

    @property
    def enabled(self) -> bool:
        """True when anything random is on (then different seeds give different runs)."""
        return any(c.enabled for c in (self.wind, self.navigation, self.comms, self.detection))


def config_problems(env: EnvironmentConfig) -> list[tuple[str, str]]:
    """``(field path, message)`` for every value out of its physical range."""
    out: list[tuple[str, str]] = []

    def check(path: str, v: float, lo: float, hi: float, unit: str = "") -> None:
        if not (isinstance(v, int | float) and math.isfinite(v) and lo <= v <= hi):
            out.append((path, f"must be within [{lo:g}, {hi:g}]{unit}, got {v!r}"))

    w, n, c, d = env.wind, env.navigation, env.comms, env.detection
    check("environment.wind.speed_mps", w.speed_mps, 0.0, 100.0, " m/s")
    check("environment.wind.from_deg", w.from_deg, -360.0, 360.0, " deg")
    check("environment.wind.gust_mps", w.gust_mps, 0.0, 50.0, " m/s")
    check("environment.wind.length_scale_m", w.length_scale_m, 1.0, 1e5, " m")
    check("environment.navigation.position_sigma_m", n.position_sigma_m, 0.0, 1e3, " m")
    check("environment.navigation.heading_sigma_deg", n.heading_sigma_deg, 0.0, 90.0, " deg")
    check("environment.navigation.correlation_s", n.correlation_s, 0.0, 1e4, " s")
    check("environment.comms.loss", c.loss, 0.0, 1.0)
    check("environment.comms.latency_s", c.latency_s, 0.0, 600.0, " s")
    check("environment.detection.probability", d.probability, 0.0, 1.0)
    return out


# -- one seed, many generators ---------------------------------------------------------------


def _key(name: str) -> int:
    """A stable 64-bit key of ``name`` (Python's ``hash`` changes per process)."""
    return int.from_bytes(hashlib.blake2b(name.encode("utf-8"), digest_size=8).digest(), "little")


class SeedTree:
    """Independent generators named by what they drive (``"wind/uav3"``): the stream of a
    name depends only on the seed and the name, never on creation order.

    >>> a, b = SeedTree(7), SeedTree(7)
    >>> _ = b.rng("comms")  # created in another order...
    >>> float(a.rng("wind/uav1").random()) == float(b.rng("wind/uav1").random())
    True
    """

    def __init__(self, seed: int) -> None:
        if not (isinstance(seed, int) and 0 <= seed < 2**63):
            raise ValueError(f"seed must be an integer in [0, 2**63), got {seed!r}")
        self.seed = seed

    def rng(self, name: str) -> np.random.Generator:
        return np.random.default_rng(np.random.SeedSequence(self.seed, spawn_key=(_key(name),)))


# -- the models -----------------------------------------------------------------------------


def _gauss_markov(x: FloatArray, a: float, sigma: float, rng: np.random.Generator) -> FloatArray:
    """One exact step of a stationary first-order Gauss–Markov process of standard
    deviation ``sigma``: ``x' = a x + sigma sqrt(1 - a^2) n``, ``a = exp(-dt / tau)``."""
    return a * x + sigma * math.sqrt(max(0.0, 1.0 - a * a)) * rng.standard_normal(x.shape)


class WindField:
    """Wind per UAV: steady plus turbulence (first-order Gauss–Markov per axis)."""

    def __init__(self, config: WindConfig, ids: Sequence[str], seeds: SeedTree) -> None:
        self.config = config
        self.ids = tuple(ids)
        self._rng = {u: seeds.rng(f"wind/{u}") for u in self.ids}
        g = config.gust_mps
        self._gust = {
            u: (g * self._rng[u].standard_normal(2) if g > 0 else np.zeros(2)) for u in self.ids
        }
        self._steady = np.array(config.steady_mps)

    def step(self, dt_s: float, airspeed_mps: dict[str, float]) -> dict[str, tuple[float, float]]:
        """Advance every UAV's turbulence by ``dt_s`` and return its wind (east, north m/s).
        Turbulence decorrelates over ``length_scale_m`` of flight at the UAV's airspeed
        (over ``length_scale_m / 1 m/s`` for a hovering multirotor)."""
        c = self.config
        out: dict[str, tuple[float, float]] = {}
        for u in self.ids:
            if c.gust_mps > 0:
                v = max(1.0, abs(airspeed_mps.get(u, 0.0)))
                a = math.exp(-dt_s * v / c.length_scale_m)
                self._gust[u] = _gauss_markov(self._gust[u], a, c.gust_mps, self._rng[u])
            w = self._steady + self._gust[u]
            out[u] = (float(w[0]), float(w[1]))
        return out


class NavigationNoise:
    """What each UAV believes: the truth plus Gauss–Markov (or white) errors."""

    def __init__(self, config: NavigationConfig, ids: Sequence[str], seeds: SeedTree) -> None:
        self.config = config
        self._rng = {u: seeds.rng(f"navigation/{u}") for u in ids}
        self._err = {u: self._fresh(u) for u in ids}

    def _fresh(self, u: str) -> FloatArray:
        c = self.config
        sig = np.array([c.position_sigma_m, c.position_sigma_m, math.radians(c.heading_sigma_deg)])
        return sig * self._rng[u].standard_normal(3)

    def step(self, dt_s: float) -> None:
        """Advance every UAV's error by ``dt_s``."""
        c = self.config
        sig = np.array([c.position_sigma_m, c.position_sigma_m, math.radians(c.heading_sigma_deg)])
        a = math.exp(-dt_s / c.correlation_s) if c.correlation_s > 0 else 0.0
        for u, e in self._err.items():
            self._err[u] = a * e + sig * math.sqrt(1.0 - a * a) * self._rng[u].standard_normal(3)

    def believed(
        self, uav: str, position: tuple[float, float], heading_rad: float
    ) -> tuple[tuple[float, float], float]:
        """The believed (position, heading) of ``uav`` whose true state is given."""
        e = self._err[uav]
        return (position[0] + float(e[0]), position[1] + float(e[1])), heading_rad + float(e[2])


@dataclass(order=True)
class _Queued:
    due_s: float
    seq: int
    message: Any = field(compare=False)


class LossyChannel(Generic[M]):
    """A link that loses messages with probability ``loss`` and delays the others by
    ``latency_s`` (FIFO among equal delivery times). Counts what it dropped."""

    def __init__(self, config: CommsConfig, rng: np.random.Generator) -> None:
        self.config = config
        self._rng = rng
        self._queue: list[_Queued] = []
        self._seq = 0
        self.sent = 0
        self.dropped = 0

    def send(self, t_s: float, message: M) -> bool:
        """Offer ``message`` at ``t_s``; False when it was lost."""
        self.sent += 1
        if self.config.loss > 0 and self._rng.random() < self.config.loss:
            self.dropped += 1
            return False
        self._seq += 1
        heapq.heappush(self._queue, _Queued(t_s + self.config.latency_s, self._seq, message))
        return True

    def deliver(self, t_s: float) -> list[M]:
        """Every message due by ``t_s``, in delivery order."""
        out: list[M] = []
        while self._queue and self._queue[0].due_s <= t_s + 1e-12:
            out.append(heapq.heappop(self._queue).message)
        return out

    @property
    def in_flight(self) -> int:
        return len(self._queue)


class Detector:
    """Whether a sensing tick detects a pop-up in range (Bernoulli per UAV, per tick)."""

    def __init__(self, config: DetectionConfig, rng: np.random.Generator) -> None:
        self.config = config
        self._rng = rng

    def detects(self) -> bool:
        p = self.config.probability
        return p >= 1.0 or (p > 0.0 and bool(self._rng.random() < p))
