"""Bootstrap intervals, seed subsets and verdict stability (uwm/stats.py) on synthetic data whose
answers are known: coverage of the interval, exact and normal-theory shares of flipped verdicts."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.stats import norm

from uwm import stats as S


def test_interval_method_follows_the_number_of_distinct_values():
    assert S.interval([0.1, 0.2, 0.4])["method"] == "BCa"
    two = S.interval([0.1, 0.2, 0.2])
    assert two["method"] == "percentile" and 0.1 <= two["low"] <= two["high"] <= 0.2
    same = S.interval([0.5, 0.5, 0.5])
    assert same["method"] == "degenerate" and same["low"] == same["high"] == 0.5
    one = S.interval([0.5])
    assert one["method"] == "none" and one["low"] is None and one["mean"] == 0.5 and one["n"] == 1
    assert S.interval([])["mean"] is None
    assert S.interval([1.0, float("nan"), 2.0, 3.0])["n"] == 3  # non-finite values are not seeds


def test_interval_is_reproducible_and_brackets_the_mean():
    v = [0.3, 0.5, 0.45, 0.61, 0.2, 0.38]
    a, b = S.interval(v), S.interval(v)
    assert a == b
    assert a["mean"] == pytest.approx(np.mean(v)) and a["low"] < a["mean"] < a["high"]
    assert S.format_interval(a, lambda x: f"{x:.2f}") == f"[{a['low']:.2f}, {a['high']:.2f}]"
    assert S.format_interval(S.interval([1.0])) == ""


def _coverage(n: int, trials: int, seed: int) -> float:
    rng = np.random.default_rng(seed)
    hits = 0
    for _ in range(trials):
        iv = S.interval(rng.normal(1.0, 2.0, n))
        hits += iv["low"] <= 1.0 <= iv["high"]
    return hits / trials


def test_bootstrap_interval_covers_near_its_nominal_rate_with_ten_seeds():
    # BCa on ten Gaussian draws covers a little under 95 % (about 0.91); 300 trials give a
    # binomial standard error of about 0.017
    cov = _coverage(10, 300, seed=1)
    assert 0.85 <= cov <= 0.99


def test_bootstrap_interval_undercovers_with_three_seeds():
    # the module's warning: with three seeds the interval is near [min, max], which holds the
    # mean with probability 1 − 2 · 2⁻³ = 0.75 for a symmetric distribution
    cov = _coverage(3, 300, seed=2)
    assert 0.6 <= cov <= 0.85


def test_restrict_drops_only_the_other_reporting_seeds():
    obj = {"seeds": [1, 2, 3, 4], "config": {"a": 1},
           "rows": [{"seed": s, "v": s} for s in (1, 2, 3, 4)],
           "extra": [{"seed": 0, "v": 0}, {"seed": 2, "v": 2}],
           "plain": [1, 2, 3]}
    out = S.restrict(obj, [1, 2, 3, 4], {2, 3})
    assert [r["seed"] for r in out["rows"]] == [2, 3]
    assert [r["seed"] for r in out["extra"]] == [0, 2]  # seed 0 is not a reporting seed: kept
    assert out["seeds"] == [2, 3] and out["plain"] == [1, 2, 3] and out["config"] is obj["config"]
    assert len(obj["rows"]) == 4 and obj["seeds"] == [1, 2, 3, 4]  # the original is untouched
    assert S.restrict(obj, [1, 2, 3, 4], {1, 2, 3, 4}) is obj
    assert S.file_seeds(obj) == [1, 2, 3, 4]
    assert S.file_seeds({"rows": [{"seed": 7}, {"seed": 5}, {"seed": 7}]}) == [5, 7]


def test_subsets_enumerate_all_when_few_and_draw_when_many():
    subs, how = S.subsets(range(10), 3)
    assert len(subs) == len(set(subs)) == 120 and "C(10, 3)" in how
    assert S.subsets(range(2), 3) == ([], "none")
    many, how = S.subsets(range(40), 3)
    assert len(many) == S.N_DRAWS and "random" in how
    assert many == S.subsets(range(40), 3)[0]  # fixed generator seed
    assert all(len(set(s)) == 3 for s in many)


def _mean_positive(values: dict):
    return lambda keep: "positive" if np.mean([values[s] for s in keep]) > 0 else "not positive"


def test_stability_equals_the_hypergeometric_share():
    # 7 seeds at +1, 3 at −1: all seeds say "positive"; a 3-seed subset says so iff it holds
    # at most one −1, i.e. in (C(7,3) + C(7,2)·C(3,1)) / C(10,3) = 98/120 of the subsets
    values = {s: (1.0 if s < 7 else -1.0) for s in range(10)}
    st = S.stability(_mean_positive(values), values, "positive")
    exact = (math.comb(7, 3) + math.comb(7, 2) * math.comb(3, 1)) / math.comb(10, 3)
    assert st["n_subsets"] == 120 and st["stability"] == pytest.approx(exact)
    assert st["counts"] == {"positive": 98, "not positive": 22}
    assert st["stability"] < S.FRAGILE


def test_stability_of_a_gaussian_rule_matches_its_flip_probability():
    # many seeds of N(μ, σ²): a 3-seed mean is N(μ, σ²/3), so "mean > 0" holds on a share
    # Φ(μ√3/σ) of the subsets (random draws here: C(3000, 3) is far too many to enumerate)
    rng = np.random.default_rng(3)
    mu, sigma = 0.5, 1.0
    values = dict(enumerate(rng.normal(mu, sigma, 3000)))
    st = S.stability(_mean_positive(values), values, "positive")
    assert st["n_subsets"] == S.N_DRAWS
    assert st["stability"] == pytest.approx(norm.cdf(mu * math.sqrt(3) / sigma), abs=0.04)


def test_stability_is_none_below_a_full_subset():
    st = S.stability(lambda keep: "x", [1, 2], "x")
    assert st["stability"] is None and st["n_subsets"] == 0
