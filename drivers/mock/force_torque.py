"""A mock F/T sensor: a settable wrench plus seeded white noise, at a nominal rate."""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from drivers.force_torque import ForceTorqueSensor, WrenchSample
from drivers.validation import finite_vector


class MockForceTorque(ForceTorqueSensor):
    """Args:
    rate_hz: Nominal sample rate [Hz] (sample times follow the wall clock).
    noise_force_n, noise_torque_nm: White-noise standard deviations.
    seed: Noise seed.
    clock: Returns the device time [s] to stamp samples with (default: wall time since
        connect). Tests pair it with a mock arm's clock so the two devices agree.
    """

    def __init__(
        self,
        rate_hz: float = 1000.0,
        noise_force_n: float = 0.02,
        noise_torque_nm: float = 0.0005,
        seed: int | None = 0,
        clock: Callable[[], float] | None = None,
    ) -> None:
        super().__init__()
        self._clock = clock
        self._rate_hz = rate_hz
        self._noise = np.array([noise_force_n] * 3 + [noise_torque_nm] * 3)
        self._rng = np.random.default_rng(seed)
        self._wrench = np.zeros(6)
        self._tare = np.zeros(6)

    @property
    def rate_hz(self) -> float:
        return self._rate_hz

    @property
    def flange_to_sensor(self) -> NDArray[np.float64]:
        return np.eye(4)

    def set_wrench(self, wrench: ArrayLike) -> None:
        """The true wrench [force (3) N; torque (3) Nm] the mock reads from now on."""
        self._wrench = finite_vector("wrench", wrench, 6)

    def _connect(self) -> None:
        self._t0 = time.perf_counter()

    def _close(self) -> None:
        pass

    def _raw(self) -> NDArray[np.float64]:
        sample: NDArray[np.float64] = self._wrench + self._noise * self._rng.standard_normal(6)
        return sample

    def _read(self, timeout_s: float) -> WrenchSample:
        elapsed = time.perf_counter() - self._t0 if self._clock is None else self._clock()
        wrench = self._raw() - self._tare
        return WrenchSample(elapsed, int(elapsed * self._rate_hz), wrench[:3], wrench[3:])

    def _bias(self, samples: int) -> None:
        self._tare = np.mean([self._raw() for _ in range(samples)], axis=0)
