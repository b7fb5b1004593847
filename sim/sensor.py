"""The camera's sensor: coverage to grey levels, with read noise, rounded to uint8.

Grey level ``background + (ball - background) * coverage``, plus Gaussian read
noise (``noise_sigma`` grey levels, from the ``numpy.random.Generator`` passed
in: one 16-bit draw per pixel looked up in a 65536-level table of Gaussian
quantiles, tails cut at 4.3 sigma), rounded half up and clipped to uint8.
The renderer draws white -> ``background`` (dark, default 60) and black ->
``ball_level`` (bright, default 200): a bright ball on a plain dark backdrop,
like a white ball against black cloth.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.special import ndtri

from sim.errors import RenderError

#: Default grey levels (also those of :mod:`sim.exact_render`).
BACKGROUND_LEVEL = 60.0
BALL_LEVEL = 200.0
#: Default read noise (grey levels, 1 sigma).
NOISE_SIGMA = 2.5
#: Levels of the read-noise quantile table (16-bit draws).
_NOISE_LEVELS = 65536


class SensorModel:
    """Grey levels and read noise of the sensor.

    Parameters
    ----------
    noise_sigma : float
        Gaussian read noise (grey levels, 1 sigma) when an ``rng`` is given.
    background, ball_level : float
        Grey levels of the backdrop (coverage 0) and of the ball (coverage 1), 0–255.
    """

    def __init__(self, noise_sigma: float = NOISE_SIGMA, background: float = BACKGROUND_LEVEL,
                 ball_level: float = BALL_LEVEL) -> None:
        if not (np.isfinite(noise_sigma) and noise_sigma >= 0):
            raise RenderError(f"noise_sigma must be >= 0 grey levels, got {noise_sigma}")
        self.noise_sigma = float(noise_sigma)
        self.background = float(background)
        self.ball_level = float(ball_level)
        self._bg32 = np.float32(self.background)
        p = (np.arange(_NOISE_LEVELS) + 0.5) / _NOISE_LEVELS
        self._noise = (self.noise_sigma * ndtri(p)).astype(np.float32)
        self._levels = np.clip(np.array([self.background]) + 0.5, 0, 255).astype(np.uint8)
        self._noisy_backdrop = np.clip((self._bg32 + self._noise) + np.float32(0.5), 0, 255).astype(np.uint8)
        self._gain32 = np.float32(self.ball_level - self.background)
        # Resampled coverage lies in [0, 1] (to float32 rounding): if every
        # grey level it can give, noise included, is well inside 0..255,
        # clipping is the identity and is skipped for rendered frames.
        extreme = float(np.abs(self._noise).max()) + 1.0
        self._no_clip = (min(self.background, self.ball_level) - extreme > 0
                         and max(self.background, self.ball_level) + extreme < 255)

    def grey(self, shape: tuple[int, ...], sub, coverage: np.ndarray, rng: np.random.Generator | None,
             rendered: bool = False) -> np.ndarray:
        """Grey levels: backdrop everywhere, ``coverage`` mapped into ``sub``; noise; uint8.

        ``sub`` is a tuple of slices of ``shape`` (or None: all backdrop).
        ``rendered``: ``coverage`` is the renderer's own resampled array (in
        [0, 1], reused in place; no clipping needed if ``_no_clip``).

        Read noise comes from one uniform 16-bit draw per pixel
        (:func:`uniform_u16`) looked up in a table of Gaussian quantiles
        (65536 levels, tails cut at 4.3 sigma): 5x cheaper than normal
        variates, and the backdrop's noisy grey levels are themselves a table
        lookup. Rounding is half up, as an ADC's.
        """
        gain = self._gain32
        if rng is None or self.noise_sigma == 0:
            out = np.full(shape, self._levels[0], dtype=np.uint8)
            if sub is not None:
                out[sub] = np.clip((gain * coverage + self._bg32) + np.float32(0.5), 0, 255)
            return out
        draw = uniform_u16(rng, shape)
        # mode="wrap" skips take's per-index bounds check (~30 % of its cost): the
        # 16-bit draws index the 65536-entry tables exactly, nothing wraps.
        out = self._noisy_backdrop.take(draw, mode="wrap")
        if sub is not None:
            # In place, in the order ((gain c + bg) + noise) + 1/2 of the backdrop table.
            grey = self._noise.take(draw[sub], mode="wrap")
            if rendered:
                level = np.multiply(coverage, gain, out=coverage)
                level += self._bg32
            else:
                level = np.multiply(coverage, gain, dtype=np.float32) + self._bg32
            grey += level
            grey += np.float32(0.5)
            if not (rendered and self._no_clip):
                np.minimum(grey, np.float32(255), out=grey)
                np.maximum(grey, np.float32(0), out=grey)
            out[sub] = grey
        return out


def uniform_u16(rng: np.random.Generator, shape: tuple[int, ...]) -> np.ndarray:
    """Independent uniform 16-bit integers (0..65535), ``shape``, from ``rng``'s bit generator.

    Each raw 64-bit output of the bit generator holds four uniform 16-bit
    words: 2.5x cheaper than ``rng.integers(0, 65536, dtype=np.uint16)``
    (which draws and masks 32 bits per value), the same distribution (words
    split in the machine's byte order: reproducible on one platform).
    """
    n = math.prod(shape)
    words = rng.bit_generator.random_raw((n + 3) // 4)
    return words.view(np.uint16)[:n].reshape(shape)
