"""Experiment `belief`: the calibration readout and its coverage, against data whose answer is known."""
from __future__ import annotations

import numpy as np

from uwm.experiments.belief import compute


def test_gaussian_readout_is_calibrated_on_heteroscedastic_data_and_a_constant_one_is_not():
    rng = np.random.default_rng(0)
    n = 6000
    Z = rng.normal(size=(n, 3))
    sd = np.exp(0.8 * Z[:, 0])  # the noise scale is read off the first feature
    v = Z @ np.array([1.0, -0.5, 0.2]) + sd * rng.normal(size=n)
    mu, s = compute.gaussian_readout(Z[:4000], v[:4000], Z[4000:], "standardised")
    inside = np.abs(v[4000:] - mu) <= compute.Z_90 * s
    cov = compute.coverage(inside, sd[4000:])
    assert abs(cov["all"] - 0.90) < 0.03
    assert all(abs(cov[t] - 0.90) < 0.05 for t in ("narrow", "middle", "wide"))
    # a readout blind to the scale: right on average, wrong in the thirds
    const = np.full_like(s, np.sqrt(np.mean((v[:4000] - Z[:4000] @ np.array([1.0, -0.5, 0.2])) ** 2)))
    flat = compute.coverage(np.abs(v[4000:] - mu) <= compute.Z_90 * const, sd[4000:])
    assert flat["narrow"] > 0.97 and flat["wide"] < 0.85


def test_coverage_splits_by_thirds_of_the_posterior_std():
    std = np.arange(9.0)
    inside = np.array([1, 1, 1, 0, 1, 0, 0, 0, 0], bool)
    cov = compute.coverage(inside, std)
    assert cov == {"all": 4 / 9, "narrow": 1.0, "middle": 1 / 3, "wide": 0.0}
