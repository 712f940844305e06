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


def test_the_posterior_in_pieces_is_the_posterior_whole(monkeypatch):
    """`evaluate_all` computes the exact posterior piece by piece (`parts`, `compute_part`) in
    its workers; joined, the pieces are the whole's arrays bit for bit, exclusions included.
    The pieces are the chunks `exact_posterior` filters one at a time: a batch of another size
    may round differently in the last bit (the moments are BLAS products over the batch)."""
    from uwm.env import EnvConfig
    from uwm.posterior import Grid
    from uwm.profiles import get_profile

    env, grid, prof = EnvConfig(), Grid(nx=96, nv=96), get_profile("smoke")
    b = compute._keep(compute._sets(env, prof)[1], slice(0, 20))
    monkeypatch.setattr(compute, "CHUNK", 7)  # three pieces: 7, 7, 6
    whole = compute.exact_posterior(env, b, grid)
    pieces = compute._joined([compute.exact_posterior(env, compute._keep(b, slice(lo, lo + 7)), grid) for lo in (0, 7, 14)])
    for k in range(len(compute.HORIZONS)):
        assert whole[0][k].keys() == pieces[0][k].keys()
        for key in whole[0][k]:
            np.testing.assert_array_equal(whole[0][k][key], pieces[0][k][key], err_msg=f"{key} at k = {k}")
    for reason in whole[1]:
        np.testing.assert_array_equal(whole[1][reason], pieces[1][reason])
    parts = compute.parts(prof, None, None)
    assert parts[0] == ("train", 0) and ("eval", 56) in parts and len(parts) == len(range(0, 80, 7)) + len(range(0, 60, 7))
