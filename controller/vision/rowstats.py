"""Per-row statistics of masked arrays, for the vision's many-frames paths."""

from __future__ import annotations

import numpy as np


def upper_medians(values: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """Per row of ``values`` (N, R), the upper middle of its ``valid`` entries (NaN: none valid).

    For one row this is ``np.partition(v, n // 2)[n // 2]``, the element the
    single-image paths take (``np.median`` would average the middle pair).
    """
    counts = valid.sum(axis=1)
    ordered = np.sort(np.where(valid, values, np.inf), axis=1)
    med = np.take_along_axis(ordered, np.minimum(counts // 2, values.shape[1] - 1)[:, None], axis=1)[:, 0]
    return np.where(counts > 0, med, np.nan)
