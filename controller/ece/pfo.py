"""Particle Filter Optimization over motion directions (RA-L Sec. V-A).

Each particle is a motion direction. One PFO trial: predict (scatter the particles with
white noise), sample a direction and execute it, then weight the particles by how close
they lie to the motion actually observed, if it exceeded the motion threshold. When the
robot is stuck nothing confirms any particle, so the noise of every trial accumulates: the
distribution widens step by step (RA-L Fig. 6) and sampling turns explorative, probing
ever farther around the blocked direction.

Particles are stored as unit vectors rather than the paper's (azimuth, elevation) pairs:
the same distribution, without the poles' singularities.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
from numpy.typing import NDArray
from pydantic import with_config

from drivers.schema import FORBID, Count, Positive


@with_config(FORBID)
@dataclass(frozen=True)
class PfoConfig:
    """PFO parameters the paper leaves open (each explained; see docs in controller/ece), all
    positive.

    Attributes:
        particles: Number of particles.
        init_spread_deg: Spread of the particles around the expected direction at the start.
        predict_noise_deg: White-noise angle added to every particle per trial; while stuck
            it accumulates (about ``predict_noise_deg · √n`` after n failed trials).
        weight_sigma_deg: Width of the likelihood around the observed direction.
        resample_tries: Draws allowed to find a direction pointing forward.
    """

    particles: Count = 100
    init_spread_deg: Positive = 8.0
    predict_noise_deg: Positive = 4.0
    weight_sigma_deg: Positive = 12.0
    resample_tries: Count = 20

    def to_json(self) -> dict[str, float]:
        return {k: float(v) for k, v in asdict(self).items()}


def _perturb(
    directions: NDArray[np.float64], sigma_rad: float, rng: np.random.Generator
) -> NDArray[np.float64]:
    """Each unit vector (N, 3) turned by a random small rotation of about ``sigma_rad``."""
    noisy = directions + rng.normal(0.0, sigma_rad, directions.shape)
    return noisy / np.linalg.norm(noisy, axis=1, keepdims=True)  # type: ignore[no-any-return]


class MotionDirectionFilter:
    """Args:
    expected: Unit direction (3,) the particles start around.
    config: Parameters.
    rng: Random source (seeded by the caller for reproducibility).
    """

    def __init__(
        self, expected: NDArray[np.float64], config: PfoConfig, rng: np.random.Generator
    ) -> None:
        self.config = config
        self._rng = rng
        start = np.tile(expected / np.linalg.norm(expected), (config.particles, 1))
        self.particles = _perturb(start, np.deg2rad(config.init_spread_deg), rng)
        self.weights = np.full(config.particles, 1.0 / config.particles)

    def predict(self) -> None:
        """Scatter every particle by the prediction noise."""
        self.particles = _perturb(
            self.particles, np.deg2rad(self.config.predict_noise_deg), self._rng
        )

    def sample(
        self,
        forward: NDArray[np.float64],
        contact: NDArray[np.float64] | None = None,
        least_contact_cosine: float = -1.0,
    ) -> NDArray[np.float64]:
        """Draw a direction by weight. Draws with ``forward`` · x ≤ 0 are redrawn (RA-L: with
        forward = m̂_obs, no moving back and forth), and so are draws with ``contact`` · x
        below ``least_contact_cosine`` (ones that would pull away from the contact the
        ECE maintains along ``contact``)."""
        for _ in range(self.config.resample_tries):
            x = self.particles[self._rng.choice(len(self.weights), p=self.weights)]
            if float(forward @ x) > 0.0 and (
                contact is None or float(contact @ x) >= least_contact_cosine
            ):
                return x.copy()  # type: ignore[no-any-return]
        return forward.copy()

    def update(self, observed_direction: NDArray[np.float64]) -> None:
        """Weight particles by a normal likelihood of their angle to the observed direction,
        then resample if the weights have degenerated."""
        cosines = np.clip(self.particles @ observed_direction, -1.0, 1.0)
        angles = np.arccos(cosines)
        sigma = np.deg2rad(self.config.weight_sigma_deg)
        likelihood = np.exp(-0.5 * (angles / sigma) ** 2) + 1e-12
        weights = self.weights * likelihood
        self.weights = weights / weights.sum()
        if 1.0 / float(np.sum(self.weights**2)) < 0.5 * len(self.weights):
            self._resample()

    def _resample(self) -> None:
        """Systematic resampling: particles in proportion to their weights, weights reset."""
        n = len(self.weights)
        positions = (self._rng.random() + np.arange(n)) / n
        index = np.searchsorted(np.cumsum(self.weights), positions)
        self.particles = self.particles[np.minimum(index, n - 1)]
        self.weights = np.full(n, 1.0 / n)

    def mean(self) -> NDArray[np.float64]:
        """Weighted mean direction (3,), normalised."""
        m: NDArray[np.float64] = self.weights @ self.particles
        return m / max(float(np.linalg.norm(m)), 1e-12)

    def spread_deg(self) -> float:
        """Weighted mean angle of the particles to their mean [deg] (how explorative)."""
        cosines = np.clip(self.particles @ self.mean(), -1.0, 1.0)
        return float(np.rad2deg(self.weights @ np.arccos(cosines)))
