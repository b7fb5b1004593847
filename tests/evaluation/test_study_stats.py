"""Study statistics: pooled TIP, paired bootstrap CI, the paper's protocol simulated."""

from __future__ import annotations

import time

import numpy as np
import pytest

from evaluation.study.stats import (
    improvement_pct,
    mean_ci,
    paired_improvement,
    paper_protocol,
    pooled_tip,
    stratified_bootstrap_indices,
    tip_summary,
)

# Sums are O(1) m and are added in different orders by the pooled and the
# bootstrap paths; 1e-9 % is ~1e5 ulp of a 20 % improvement, far below any
# statistical effect and far above float64 summation error for n <= 100.
EXACT = 1e-9


def table(rng: np.random.Generator, n: int, tip: float = 0.5, spread: float = 0.1) -> np.ndarray:
    """A synthetic (n, 2) trial table: v_sum in [1, 3) m, TIP = tip (1 + spread N(0, 1))."""
    v = rng.uniform(1.0, 3.0, n)
    return np.column_stack([v * tip * (1.0 + spread * rng.standard_normal(n)).clip(0.05), v])


def test_pooled_tip_is_a_ratio_of_sums_not_a_mean_of_ratios():
    sums = np.array([[1.0, 1.0], [1.0, 9.0]])  # trial TIPs 1.0 and 0.111
    assert pooled_tip(sums) == pytest.approx(2.0 / 10.0, abs=EXACT)
    assert tip_summary(sums)["mean"] == pytest.approx((1.0 + 1.0 / 9.0) / 2.0, abs=EXACT)


def test_improvement_of_a_scaled_error_is_exact():
    base = table(np.random.default_rng(1), 30)
    improved = base * [0.8, 1.0]  # every trial's error 20 % smaller on the same motion
    assert improvement_pct(base, improved) == pytest.approx(20.0, abs=EXACT)
    result = paired_improvement(base, improved, np.repeat(["line", "circle", "eight"], 10), n_boot=200)
    assert result["mean"] == pytest.approx(20.0, abs=EXACT)
    assert result["ci95"] == pytest.approx([20.0, 20.0], abs=EXACT)
    assert result["half_width"] == pytest.approx(0.0, abs=EXACT)
    assert result["per_trial"]["min"] == pytest.approx(20.0, abs=EXACT)
    assert result["per_trial"]["std"] == pytest.approx(0.0, abs=EXACT)
    assert result["n"] == 30


def test_paired_improvement_pools_and_differs_from_the_per_trial_mean():
    # Pair 0: a short trial improved by 50 %; pair 1: a long trial unchanged.
    base = np.array([[1.0, 1.0], [9.0, 9.0]])
    improved = np.array([[0.5, 1.0], [9.0, 9.0]])
    result = paired_improvement(base, improved, ["a", "b"], n_boot=50)
    assert result["mean"] == pytest.approx(100.0 * (1 - 9.5 / 10.0), abs=EXACT)  # 5 %
    assert result["per_trial"]["mean"] == pytest.approx(25.0, abs=EXACT)
    # One pair per stratum: every resample is the study itself.
    assert result["ci95"] == pytest.approx([5.0, 5.0], abs=EXACT)


def test_tip_summary_fields():
    sums = np.column_stack([np.arange(1.0, 11.0), np.full(10, 2.0)])  # TIPs 0.5 ... 5.0
    s = tip_summary(sums)
    assert s["n"] == 10
    assert s["pooled"] == pytest.approx(55.0 / 20.0, abs=EXACT)
    assert (s["min"], s["max"], s["p50"]) == pytest.approx((0.5, 5.0, 2.75), abs=EXACT)
    assert s["std"] == pytest.approx(np.std(np.arange(1.0, 11.0) / 2, ddof=1), abs=EXACT)
    assert s["p05"] < s["p50"] < s["p95"]
    assert tip_summary([[1.0, 2.0]])["std"] == 0.0


def test_stratified_resampling_keeps_strata_sizes():
    strata = np.array(["line"] * 3 + ["circle"] * 7 + ["eight"] * 5)[np.random.default_rng(2).permutation(15)]
    idx = stratified_bootstrap_indices(strata, n_boot=500, seed=3)
    assert idx.shape == (500, 15)
    assert np.all(strata[idx] == strata)
    # It does resample: rows are not all the identity.
    assert np.mean(idx != np.arange(15)) > 0.5


def test_bootstrap_resamples_pairs_together():
    # Base and improved share a large motion-driven spread; their ratio is a
    # constant 0.9 on every pair, so only a pair-preserving bootstrap gives a
    # zero-width interval.
    rng = np.random.default_rng(4)
    base = table(rng, 40, spread=0.5)
    improved = base * [0.9, 1.0]
    result = paired_improvement(base, improved, np.zeros(40), n_boot=300, seed=5)
    assert result["half_width"] == pytest.approx(0.0, abs=EXACT)


def test_ci_covers_the_true_improvement():
    # Trials whose error is 20 % smaller in expectation on the same motion;
    # a common motion factor (sd 0.3) plus independent noise (sd 0.1) per set.
    # The ratio of expectations is exactly 20 %, so a 95 % CI should cover it
    # in ~95 of 100 repetitions; 90 is ~2.2 binomial sd (sqrt(100 .95 .05))
    # below that and leaves room for the percentile bootstrap's small-sample
    # under-coverage of a ratio (n = 60 pairs; measured 92/93/94 for n = 40/60/80).
    covered = 0
    for rep in range(100):
        rng = np.random.default_rng(1000 + rep)
        n = 60
        v = rng.uniform(1.0, 3.0, n)
        motion = np.exp(0.3 * rng.standard_normal(n) - 0.3**2 / 2)  # mean 1
        e_b = 0.5 * v * motion * (1.0 + 0.1 * rng.standard_normal(n))
        e_i = 0.4 * v * motion * (1.0 + 0.1 * rng.standard_normal(n))
        strata = np.repeat(["line", "circle"], n // 2)
        lo, hi = paired_improvement(np.column_stack([e_b, v]), np.column_stack([e_i, v]), strata,
                                    n_boot=400, seed=rep)["ci95"]
        covered += lo <= 20.0 <= hi
    assert covered >= 90


def test_level_widens_the_interval():
    rng = np.random.default_rng(6)
    base, improved = table(rng, 30), table(rng, 30)
    strata = np.zeros(30)
    narrow = paired_improvement(base, improved, strata, n_boot=500, level=0.5)["ci95"]
    wide = paired_improvement(base, improved, strata, n_boot=500, level=0.99)["ci95"]
    assert wide[0] < narrow[0] < narrow[1] < wide[1]


def test_same_seed_same_numbers():
    rng = np.random.default_rng(7)
    base, improved = table(rng, 25), table(rng, 25)
    strata = np.arange(25) % 3
    assert paired_improvement(base, improved, strata, seed=11) == paired_improvement(
        base, improved, strata, seed=11)
    assert paper_protocol(base, improved, strata, seed=11) == paper_protocol(base, improved, strata, seed=11)
    assert mean_ci(base[:, 0], seed=11) == mean_ci(base[:, 0], seed=11)
    assert paired_improvement(base, improved, strata, seed=11) != paired_improvement(
        base, improved, strata, seed=12)


def test_mean_ci():
    x = np.random.default_rng(8).normal(3.0, 1.0, 200)
    result = mean_ci(x, n_boot=1000, seed=0)
    assert result["n"] == 200
    assert result["mean"] == pytest.approx(float(np.mean(x)), abs=EXACT)
    lo, hi = result["ci95"]
    # The bootstrap half-width approximates 1.96 sd / sqrt(n) = 0.139; 25 %
    # covers the sample sd's error at n = 200 (~5 %) and the bootstrap's
    # Monte-Carlo error at 1000 resamples (~5 %) with margin.
    assert (hi - lo) / 2 == pytest.approx(1.96 * np.std(x, ddof=1) / np.sqrt(200), rel=0.25)
    assert mean_ci([2.0], n_boot=10)["ci95"] == [2.0, 2.0]


def test_paper_protocol_on_identical_sets_with_small_spread():
    rng = np.random.default_rng(9)
    sums = table(rng, 100, spread=0.03)
    strata = np.repeat(["line", "circle", "eight", "square"], 25)
    result = paper_protocol(sums, sums, strata, n_draws=5000, seed=1)
    stats = result["improvement_pct"]
    # Pooling four trials of 3 % spread: the draws have sd ~ 100 sqrt(2) 0.03 / 2 ~ 2 %;
    # the median of a difference of two equally distributed picks is ~0 within ~0.5 %.
    assert abs(stats["p50"]) < 0.5
    assert abs(stats["mean"]) < 0.5
    assert 0.5 < stats["std"] < 5.0
    assert result["p_ge_19_5"] == 0.0  # ~9 sd away
    assert result["n_draws"] == 5000 and result["threshold_pct"] == 19.5
    hist = result["histogram"]
    assert len(hist["edges"]) == 51 and len(hist["counts"]) == 50 and sum(hist["counts"]) == 5000
    assert hist["edges"][0] == pytest.approx(stats["p05"], abs=10) and hist["edges"][0] <= stats["p05"]


def test_paper_protocol_with_large_spread_can_show_19_5_percent_by_chance():
    rng = np.random.default_rng(10)
    sums = table(rng, 100, spread=0.3)
    strata = np.repeat(["line", "circle", "eight", "square"], 25)
    result = paper_protocol(sums, sums, strata, n_draws=20000, seed=2)
    # sd of a draw ~ 100 sqrt(2) 0.3 / 2 ~ 21 % to first order (measured ~28 %: the ratio's
    # tails), so 19.5 % is ~1 sd away and P ~ 0.2 (measured 0.21); the bounds allow for the table.
    assert 0.05 < result["p_ge_19_5"] < 0.4
    # The median is 0 by symmetry up to Monte-Carlo and finite-table noise (measured 0.2 %).
    assert abs(result["improvement_pct"]["p50"]) < 3.0


def test_paper_protocol_never_pairs_a_trial_with_itself():
    # A stratum of two trials: base and improved picks are always the two
    # different ones, so the improvement takes exactly two values.
    sums = np.array([[1.0, 1.0], [2.0, 1.0]])
    result = paper_protocol(sums, sums, ["a", "a"], n_draws=1000, seed=0)
    assert result["improvement_pct"]["p05"] == pytest.approx(-100.0, abs=EXACT)
    assert result["improvement_pct"]["p95"] == pytest.approx(50.0, abs=EXACT)
    assert result["p_ge_19_5"] == pytest.approx(0.5, abs=0.06)  # binomial sd of 1000 draws: 0.016
    # A stratum of one trial can only be paired with itself.
    single = paper_protocol(sums[:1], sums[:1] * [0.5, 1.0], ["a"], n_draws=10, seed=0)
    assert single["improvement_pct"]["mean"] == pytest.approx(50.0, abs=EXACT)
    assert single["p_ge_19_5"] == 1.0


def test_paper_protocol_is_fast():
    rng = np.random.default_rng(11)
    base, improved = table(rng, 100), table(rng, 100)
    strata = np.repeat(["line", "circle", "eight", "square", "helix"], 20)
    start = time.perf_counter()
    paper_protocol(base, improved, strata)
    # The brief's budget; a vectorised run takes ~10 ms, so this holds on a busy shared core.
    assert time.perf_counter() - start < 0.5


@pytest.mark.parametrize(
    ("base", "improved", "strata", "match"),
    [
        (np.ones((3, 3)), np.ones((3, 2)), np.zeros(3), r"base must have shape \(n, 2\)"),
        (np.ones((3, 2)), np.ones((4, 2)), np.zeros(3), "same trials"),
        (np.ones((3, 2)), np.ones((3, 2)), np.zeros(4), r"strata must have shape \(n,\)"),
        (np.ones((0, 2)), np.ones((0, 2)), np.zeros(0), "n >= 1"),
        (np.array([[1.0, 0.0]]), np.ones((1, 2)), np.zeros(1), "v_sum .* must be > 0"),
        (np.array([[-1.0, 1.0]]), np.ones((1, 2)), np.zeros(1), "e_sum .* must be >= 0"),
        (np.array([[np.nan, 1.0]]), np.ones((1, 2)), np.zeros(1), "finite"),
    ],
)
def test_bad_tables_raise(base, improved, strata, match):
    with pytest.raises(ValueError, match=match):
        paired_improvement(base, improved, strata, n_boot=10)
    with pytest.raises(ValueError, match=match):
        paper_protocol(base, improved, strata, n_draws=10)


def test_bad_arguments_raise():
    sums = np.ones((4, 2))
    with pytest.raises(ValueError, match="level"):
        paired_improvement(sums, sums, np.zeros(4), level=95)
    with pytest.raises(ValueError, match="n_boot"):
        paired_improvement(sums, sums, np.zeros(4), n_boot=0)
    with pytest.raises(ValueError, match="n_draws"):
        paper_protocol(sums, sums, np.zeros(4), n_draws=1)
    with pytest.raises(ValueError, match=r"values must have shape \(n,\)"):
        mean_ci(np.ones((2, 2)))
    with pytest.raises(ValueError, match=r"sums must have shape \(n, 2\)"):
        pooled_tip([1.0, 2.0])
