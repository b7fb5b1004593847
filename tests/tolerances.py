"""The one tolerance helper for comparing two *different* code paths.

Bit-identity holds only for the same code path run twice on one machine
(determinism). Two different paths computing the same formula (scalar vs
array, batched vs one by one, a window vs a crop of the full frame) may round
differently: numpy's ``@`` on small matrices goes to OpenBLAS, whose kernels
differ by CPU (on an AVX-512 machine a scalar formula and ``R @ p`` differed by
one ulp, DESIGN.md), and reductions over differently shaped arrays sum in a
different order. Such comparisons state their tolerance in ulps.
"""

from __future__ import annotations

import numpy as np

EPS = np.finfo(float).eps


def assert_close_ulps(actual, desired, ulps: float, err_msg: str = "") -> None:
    """``|actual - desired| <= ulps * eps * max(|actual|, |desired|)``, the max over all elements.

    The scale is the largest magnitude in the arrays, not each element's own:
    a component near zero that comes out of a sum of larger terms carries the
    rounding error of those terms (e.g. one coordinate of ``R @ p``).
    """
    a = np.asarray(actual, dtype=float)
    b = np.asarray(desired, dtype=float)
    assert a.shape == b.shape, f"shapes differ: {a.shape} vs {b.shape}"
    scale = max(float(np.max(np.abs(a), initial=0.0)), float(np.max(np.abs(b), initial=0.0)))
    np.testing.assert_allclose(a, b, rtol=0, atol=ulps * EPS * scale,
                               err_msg=err_msg or f"differ by more than {ulps} ulps of {scale:.3g}")
