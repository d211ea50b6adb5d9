"""Joint encoders and the velocity-measurement circuit (section 2, 5.1, Fig. 7).

Position: quantized to one count, 2 pi / 2^16 (joints 1-4) or 2 pi / 2^15 (5-6).
ASSUMPTION: count boundaries sit half a count either side of the DH zero (round to
nearest), so q = 0 reads 0.
Velocity: quantized at 1/128 of full scale (256 or 512 deg/s); readings truncate
toward zero, so speeds below one quantum (2 or 4 deg/s, the minimum detectable speed)
read 0 (the dead band), and saturate at +-full scale (5.3).
Optional noise (injected numpy Generator) is added before quantization.
"""

from __future__ import annotations

import numpy as np


class Encoders:
    def __init__(
        self,
        position_step: np.ndarray,
        velocity_quantum: np.ndarray,
        velocity_full_scale: np.ndarray,
        *,
        velocity_noise_sd: np.ndarray | None = None,
        position_noise_sd: np.ndarray | None = None,
        rng: np.random.Generator | None = None,
        quantize_velocity: bool = True,
    ) -> None:
        self.position_step = np.asarray(position_step, dtype=float)
        self.velocity_quantum = np.asarray(velocity_quantum, dtype=float)
        self.levels = np.round(np.asarray(velocity_full_scale) / self.velocity_quantum)
        self.velocity_noise_sd = velocity_noise_sd
        self.position_noise_sd = position_noise_sd
        noisy = any(x is not None and np.any(np.asarray(x) > 0) for x in (velocity_noise_sd, position_noise_sd))
        if noisy and rng is None:
            raise ValueError("encoder noise needs an injected numpy.random.Generator")
        self.rng = rng
        self.quantize_velocity = quantize_velocity
        self.full_scale = np.asarray(velocity_full_scale, dtype=float)

    def position(self, q: np.ndarray) -> np.ndarray:
        if self.position_noise_sd is not None and self.rng is not None:
            q = q + self.rng.normal(0.0, 1.0, q.shape) * self.position_noise_sd
        return np.round(q / self.position_step) * self.position_step

    def velocity(self, qd: np.ndarray) -> np.ndarray:
        if self.velocity_noise_sd is not None and self.rng is not None:
            qd = qd + self.rng.normal(0.0, 1.0, qd.shape) * self.velocity_noise_sd
        if not self.quantize_velocity:
            return np.minimum(np.maximum(qd, -self.full_scale), self.full_scale)
        levels = np.minimum(np.floor(np.abs(qd) / self.velocity_quantum), self.levels)
        return np.sign(qd) * levels * self.velocity_quantum
