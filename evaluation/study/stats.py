"""Statistics of a study: pooled TIP, paired improvements with bootstrap CIs, the paper's protocol.

Trials are given as their two TIP sums (:func:`evaluation.tip.tip_sums`): for
trial ``j``, ``e_sum_j = sum_k |e(k)|`` (m) and ``v_sum_j = T sum_k |v(k)|``
(m), so the TIP of the trial is ``e_sum_j / v_sum_j`` (dimensionless, in
samples of the ball's own motion). A table of ``n`` trials is an array
``sums`` of shape (n, 2) with columns ``(e_sum, v_sum)``.

Pooling
-------
The TIP of many trials is the TIP of their concatenation: a ratio of pooled
sums, ``sum_j e_sum_j / sum_j v_sum_j``, never a mean of the per-trial ratios
(which over-weights short or slow trials, whose small ``v_sum`` makes their
ratio large and noisy). Every improvement here is computed from pooled TIPs::

    improvement = 100 (1 - TIP_improved / TIP_base)   [%]

Pairs and common random numbers
-------------------------------
In a study, trial ``j`` of the base set and trial ``j`` of the improved set
run the *same* ball motion (same seed, common random numbers). Most of the
trial-to-trial spread of TIP comes from the motion (speed, phase, the
acquisition), and it is shared by both members of a pair, so it cancels in
their comparison. A bootstrap that resampled the two sets independently would
throw that cancellation away and report an interval as wide as the spread of
single trials; :func:`paired_improvement` therefore resamples *pairs* (the
row ``j`` of both tables together), and does so within each stratum (the
trajectory of the trial) so every bootstrap replicate keeps the study's
design: the same number of trials per trajectory.

The paper's Table 2 reports one figure per parameter set with no
uncertainty, from separate runs; :func:`paper_protocol` simulates exactly
that — one unpaired trial per set and trajectory on independent motions — to
show how large an "improvement" such a protocol can produce by chance.

Determinism: every random function takes ``seed`` and draws from
``np.random.default_rng(seed)`` only, in a fixed order, so the same inputs and
seed give the same numbers bit for bit.
"""

from __future__ import annotations

import numpy as np

#: Bins of the :func:`paper_protocol` histogram.
HISTOGRAM_BINS = 50


# ------------------------------------------------------------------ checks
def check_sums(sums: np.ndarray, name: str = "sums") -> np.ndarray:
    """Validate and coerce a trial table: float array of shape (n, 2), n >= 1.

    Raises
    ------
    ValueError
        Unless the shape is (n, 2) with n >= 1, every value is finite, every
        ``e_sum`` is >= 0 and every ``v_sum`` is > 0 (a trial whose ball never
        moved has no TIP).
    """
    arr = np.asarray(sums, dtype=float)
    if arr.ndim != 2 or arr.shape[1] != 2 or arr.shape[0] < 1:
        raise ValueError(
            f"{name} must have shape (n, 2) = columns (e_sum, v_sum) with n >= 1, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite")
    if np.any(arr[:, 0] < 0):
        raise ValueError(f"{name}: e_sum (column 0) must be >= 0, got min {float(arr[:, 0].min())!r}")
    if np.any(arr[:, 1] <= 0):
        raise ValueError(f"{name}: v_sum (column 1) must be > 0 (the ball must move), "
                         f"got min {float(arr[:, 1].min())!r}")
    return arr


def _check_pairs(base: np.ndarray, improved: np.ndarray, strata: np.ndarray):
    b = check_sums(base, "base")
    i = check_sums(improved, "improved")
    if b.shape != i.shape:
        raise ValueError(f"base and improved must hold the same trials (row j of each is pair j), "
                         f"got shapes {b.shape} and {i.shape}")
    s = np.asarray(strata)
    if s.shape != (b.shape[0],):
        raise ValueError(f"strata must have shape (n,) = ({b.shape[0]},), one label per pair, got {s.shape}")
    return b, i, s


def _check_level(level: float) -> None:
    if not 0.0 < level < 1.0:
        raise ValueError(f"level must lie in (0, 1), got {level!r}")


def _check_count(value: int, name: str, minimum: int = 1) -> None:
    if int(value) != value or value < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")


def _std(x: np.ndarray) -> float:
    """Sample standard deviation (ddof=1); 0 for a single value."""
    return float(np.std(x, ddof=1)) if x.size > 1 else 0.0


# ------------------------------------------------------------- pooled TIP
def pooled_tip(sums: np.ndarray) -> float:
    """TIP of many trials pooled: ``sum e_sum / sum v_sum`` (dimensionless).

    Parameters
    ----------
    sums : array-like, shape (n, 2)
        Columns ``(e_sum, v_sum)`` in m (see the module docstring).
    """
    arr = check_sums(sums)
    return float(np.sum(arr[:, 0]) / np.sum(arr[:, 1]))


def improvement_pct(base_sums: np.ndarray, improved_sums: np.ndarray) -> float:
    """``100 (1 - pooled_tip(improved) / pooled_tip(base))`` in %; positive when ``improved`` tracks better.

    The two tables need not have the same number of trials.
    """
    return 100.0 * (1.0 - pooled_tip(improved_sums) / pooled_tip(base_sums))


def trial_tips(sums: np.ndarray) -> np.ndarray:
    """The single-trial TIPs ``e_sum / v_sum``, shape (n,)."""
    arr = check_sums(sums)
    return arr[:, 0] / arr[:, 1]


def tip_summary(sums: np.ndarray) -> dict:
    """Pooled TIP and the spread of the single-trial TIPs.

    Returns
    -------
    dict
        ``pooled`` (ratio of pooled sums), and over the single-trial TIPs:
        ``mean``, ``std`` (ddof=1; 0 for n = 1), ``min``, ``max``, ``p05``,
        ``p50``, ``p95`` (linear-interpolated percentiles), and ``n``.
    """
    tips = trial_tips(sums)
    p05, p50, p95 = np.percentile(tips, [5.0, 50.0, 95.0])
    return {
        "pooled": pooled_tip(sums),
        "mean": float(np.mean(tips)),
        "std": _std(tips),
        "min": float(np.min(tips)),
        "max": float(np.max(tips)),
        "p05": float(p05),
        "p50": float(p50),
        "p95": float(p95),
        "n": int(tips.size),
    }


# --------------------------------------------------------------- bootstrap
def stratified_bootstrap_indices(strata: np.ndarray, *, n_boot: int, seed: int) -> np.ndarray:
    """Bootstrap resamples drawn with replacement within each stratum.

    Parameters
    ----------
    strata : array-like, shape (n,)
        A label per trial (e.g. its trajectory name).
    n_boot : int
        Number of resamples.
    seed : int

    Returns
    -------
    idx : ndarray of int, shape (n_boot, n)
        ``idx[b, k]`` is a trial drawn uniformly from the stratum of trial
        ``k``, so ``strata[idx[b]] == strata`` for every resample ``b``: each
        replicate keeps the number of trials per stratum.
    """
    _check_count(n_boot, "n_boot")
    s = np.asarray(strata)
    if s.ndim != 1 or s.size < 1:
        raise ValueError(f"strata must have shape (n,) with n >= 1, got {s.shape}")
    rng = np.random.default_rng(seed)
    labels, inverse = np.unique(s, return_inverse=True)
    idx = np.empty((int(n_boot), s.size), dtype=np.intp)
    for label in range(labels.size):  # in sorted label order: the draws do not depend on the rows' order
        members = np.flatnonzero(inverse == label)
        idx[:, members] = members[rng.integers(0, members.size, size=(int(n_boot), members.size))]
    return idx


def _ratio_improvement(e_base, v_base, e_improved, v_improved) -> np.ndarray:
    """Elementwise ``100 (1 - (e_i / v_i) / (e_b / v_b))`` of pooled sums."""
    return 100.0 * (1.0 - (e_improved / v_improved) / (e_base / v_base))


def _interval(samples: np.ndarray, level: float) -> list[float]:
    tail = 100.0 * (1.0 - level) / 2.0
    lo, hi = np.percentile(samples, [tail, 100.0 - tail])
    return [float(lo), float(hi)]


def paired_improvement(
    base: np.ndarray,
    improved: np.ndarray,
    strata: np.ndarray,
    *,
    n_boot: int = 2000,
    seed: int = 0,
    level: float = 0.95,
) -> dict:
    """Improvement of ``improved`` over ``base`` on paired trials, with a stratified bootstrap CI.

    Parameters
    ----------
    base, improved : array-like, shape (n, 2)
        Trial tables ``(e_sum, v_sum)`` in m; row ``j`` of both is the same
        ball motion run with the two parameter sets.
    strata : array-like, shape (n,)
        The stratum (trajectory) of each pair.
    n_boot : int
        Bootstrap resamples.
    seed : int
    level : float
        Coverage of the interval (0.95 gives the 2.5 % and 97.5 % percentiles).

    Returns
    -------
    dict
        ``mean``: :func:`improvement_pct` of the pooled tables (%);
        ``ci95``: ``[lo, hi]`` (%), the percentile bootstrap interval at
        ``level`` (named for the default), from resampling whole pairs within
        each stratum and recomputing the pooled improvement; ``level``;
        ``half_width``: ``(hi - lo) / 2``; ``n``: number of pairs;
        ``per_trial``: ``mean``, ``std`` (ddof=1), ``min``, ``max`` of the
        per-pair improvements ``100 (1 - tip_improved_j / tip_base_j)``.

    Raises
    ------
    ValueError
        On tables of different or wrong shapes, strata not of shape (n,),
        invalid sums, ``n_boot < 1`` or ``level`` outside (0, 1).
    """
    b, i, s = _check_pairs(base, improved, strata)
    _check_level(level)
    idx = stratified_bootstrap_indices(s, n_boot=n_boot, seed=seed)
    boot = _ratio_improvement(b[idx, 0].sum(axis=1), b[idx, 1].sum(axis=1),
                              i[idx, 0].sum(axis=1), i[idx, 1].sum(axis=1))
    lo, hi = _interval(boot, level)
    per_pair = 100.0 * (1.0 - trial_tips(i) / trial_tips(b))
    return {
        "mean": improvement_pct(b, i),
        "ci95": [lo, hi],
        "level": float(level),
        "half_width": (hi - lo) / 2.0,
        "n": int(b.shape[0]),
        "per_trial": {
            "mean": float(np.mean(per_pair)),
            "std": _std(per_pair),
            "min": float(np.min(per_pair)),
            "max": float(np.max(per_pair)),
        },
    }


def mean_ci(values: np.ndarray, *, n_boot: int = 2000, seed: int = 0, level: float = 0.95) -> dict:
    """Mean of a per-trial scalar with a percentile bootstrap CI of the mean.

    Parameters
    ----------
    values : array-like, shape (n,)
        Finite values, n >= 1 (any unit; the result has the same).

    Returns
    -------
    dict
        ``mean``, ``ci95`` (``[lo, hi]`` at ``level``), ``n``.
    """
    x = np.asarray(values, dtype=float)
    if x.ndim != 1 or x.size < 1:
        raise ValueError(f"values must have shape (n,) with n >= 1, got {x.shape}")
    if not np.all(np.isfinite(x)):
        raise ValueError("values must be finite")
    _check_count(n_boot, "n_boot")
    _check_level(level)
    rng = np.random.default_rng(seed)
    boot = x[rng.integers(0, x.size, size=(int(n_boot), x.size))].mean(axis=1)
    return {"mean": float(np.mean(x)), "ci95": _interval(boot, level), "n": int(x.size)}


# ---------------------------------------------------------- paper protocol
def paper_protocol(
    base: np.ndarray,
    improved: np.ndarray,
    strata: np.ndarray,
    *,
    n_draws: int = 20000,
    seed: int = 0,
    threshold: float = 19.5,
) -> dict:
    """The paper's Table 2 protocol simulated: one unpaired trial per parameter set and stratum.

    In each draw, for every stratum, a base trial ``i`` and an improved trial
    ``j`` are picked uniformly and independently among that stratum's trials,
    with ``j != i`` when the stratum has at least two (separate runs see
    different ball motions; a stratum of one trial can only give ``j = i``).
    The picked sums are pooled over the strata and the improvement computed as
    in :func:`improvement_pct`.

    Parameters
    ----------
    base, improved : array-like, shape (n, 2)
        Trial tables ``(e_sum, v_sum)`` in m, as for :func:`paired_improvement`.
    strata : array-like, shape (n,)
    n_draws : int
        Simulated protocols (>= 2).
    seed : int
    threshold : float
        Improvement (%) whose probability is reported (the paper's 19.5 %).

    Returns
    -------
    dict
        ``improvement_pct``: ``mean``, ``std`` (ddof=1), ``p05``, ``p50``,
        ``p95`` of the simulated improvements (%); ``p_ge_19_5``: fraction of
        draws with improvement >= ``threshold``; ``threshold_pct``;
        ``n_draws``; ``histogram``: ``edges`` (51, %) spanning the draws and
        ``counts`` (50).
    """
    b, i, s = _check_pairs(base, improved, strata)
    _check_count(n_draws, "n_draws", minimum=2)
    n_draws = int(n_draws)
    rng = np.random.default_rng(seed)
    labels, inverse = np.unique(s, return_inverse=True)
    pooled = np.zeros((4, n_draws))  # e_base, v_base, e_improved, v_improved summed over strata
    for label in range(labels.size):
        members = np.flatnonzero(inverse == label)
        m = members.size
        pick_b = rng.integers(0, m, size=n_draws)
        # i + 1 + U{0..m-2} (mod m) is uniform over the m - 1 trials other than i.
        pick_i = (pick_b + 1 + rng.integers(0, m - 1, size=n_draws)) % m if m >= 2 else pick_b
        rows_b, rows_i = members[pick_b], members[pick_i]
        pooled += np.stack([b[rows_b, 0], b[rows_b, 1], i[rows_i, 0], i[rows_i, 1]])
    draws = _ratio_improvement(*pooled)
    p05, p50, p95 = np.percentile(draws, [5.0, 50.0, 95.0])
    counts, edges = np.histogram(draws, bins=HISTOGRAM_BINS)
    return {
        "improvement_pct": {
            "mean": float(np.mean(draws)),
            "std": _std(draws),
            "p05": float(p05),
            "p50": float(p50),
            "p95": float(p95),
        },
        "p_ge_19_5": float(np.mean(draws >= threshold)),
        "threshold_pct": float(threshold),
        "n_draws": n_draws,
        "histogram": {"edges": edges.tolist(), "counts": counts.tolist()},
    }
