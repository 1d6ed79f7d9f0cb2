"""Joint encoders: what the controller reads instead of the true joint angles.

reading = r (floor((q + n) / r) + 1/2), n ~ N(0, sigma^2) per joint and sample, r the
resolution: the centre of the count the noisy angle falls in (an unbiased reading of a
uniform quantizer). ``resolution = 0`` skips quantization, ``noise = 0`` the noise.
Velocities are read noise-free [A]: on the Bravo they come from the motor side, before the
120:1 gearbox, so their quantization is 120 times finer than the joint's.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from bravo_sim import limits

ENCODER_RESOLUTION_14BIT = 2.0 * math.pi / 2**14
"""[rad] 0.38 mrad: a 14-bit absolute encoder on the joint's output [A]. Blueprint Lab
publishes no joint-encoder resolution; 12-16 bit magnetic absolute encoders are what
compact actuators of this class use."""


@dataclass(frozen=True)
class EncoderModel:
    """Noise and quantization of the joint-angle readings.

    Attributes:
        noise: Standard deviation of the reading [rad], within [0, limits.ENCODER_MAX_RAD].
        resolution: Quantization step [rad] (0: none), within the same bounds.
    """

    noise: float = 0.0
    resolution: float = 0.0

    def __post_init__(self):
        for name in ("noise", "resolution"):
            limits.encoder(name, getattr(self, name))

    @property
    def ideal(self) -> bool:
        """True when the reading is the true angle."""
        return self.noise == 0.0 and self.resolution == 0.0

    def sample_noise(self, rng: np.random.Generator, samples: int, joints: int = 6) -> np.ndarray:
        """Pre-sampled reading noise (samples, joints) [rad]."""
        if self.noise == 0.0:
            return np.zeros((samples, joints))
        return self.noise * rng.standard_normal((samples, joints))

    def reader(self, true_q: np.ndarray, out: np.ndarray, noise: np.ndarray) -> Callable[[int], None]:
        """A closure ``read(k)`` writing sample k's reading of ``true_q`` into ``out``; its
        buffers are bound once, so a call allocates nothing.

        Args:
            true_q: View of the true angles (joints,) [rad].
            out: Where the controller reads them (joints,).
            noise: From :meth:`sample_noise`.
        """
        rows = list(noise)
        add = np.add
        if self.resolution == 0.0:

            def read(k: int) -> None:
                add(true_q, rows[k], out=out)

            return read
        step, inverse = self.resolution, 1.0 / self.resolution
        multiply, floor = np.multiply, np.floor

        def read_quantized(k: int) -> None:
            add(true_q, rows[k], out=out)
            multiply(out, inverse, out=out)
            floor(out, out=out)
            add(out, 0.5, out=out)
            multiply(out, step, out=out)

        return read_quantized
