"""The spring adapter gives exactly what `uwm.env` gives, byte for byte."""
import numpy as np
import pytest

from uwm import env as E
from uwm.posterior import Grid, GridFilter
from uwm.testbeds import spring as S


def _same_bytes(a: np.ndarray, b: np.ndarray) -> bool:
    return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()


@pytest.mark.parametrize("cfg", [E.EnvConfig(), E.EnvConfig(obs_phase=2, omega=1.0)], ids=["default", "phase2"])
@pytest.mark.parametrize("passive", [False, True])
def test_adapter_is_byte_identical_to_the_simulator(cfg, passive):
    ra, rb = np.random.default_rng(11), np.random.default_rng(11)
    ep = S.SpringTestbed(cfg, passive=passive).sample(32, 20, ra)
    b = E.trajectories(cfg, 32, 20, rb, passive=passive)
    assert _same_bytes(ep.tokens, b.tokens) and _same_bytes(ep.actions, b.actions)
    assert _same_bytes(np.ascontiguousarray(ep.state[..., 0]), b.x)
    assert _same_bytes(np.ascontiguousarray(ep.state[..., 1]), b.v)
    assert ra.bit_generator.state == rb.bit_generator.state  # the same draws, no more
    back = S.SpringTestbed.as_batch(ep)
    assert _same_bytes(back.tokens, b.tokens) and np.array_equal(back.v, b.v)


def test_the_byte_comparison_catches_a_different_draw():
    ep = S.SpringTestbed().sample(32, 20, np.random.default_rng(11))
    b = E.trajectories(E.EnvConfig(), 32, 20, np.random.default_rng(12))
    assert not _same_bytes(ep.tokens, b.tokens)
    assert not _same_bytes(ep.tokens, ep.tokens.astype(np.int32))


def test_tokenise_is_the_simulator_binning_without_the_mask():
    cfg = E.EnvConfig()
    tb = S.SpringTestbed(cfg)
    ep = tb.sample(16, 20, np.random.default_rng(0))
    seen = ep.observed
    np.testing.assert_array_equal(tb.tokenise(ep.state[..., 0])[seen], ep.tokens[seen])
    assert (tb.tokenise(ep.state[..., 0]) < cfg.n_bins).all()
    assert tb.tokenise(np.float64(5.0)) == cfg.n_bins - 1 and tb.tokenise(-5.0) == 0
    assert (tb.n_tokens, tb.mask_token, tb.n_actions, tb.a0) == (17, 16, 5, 2)


def test_posterior_is_the_grid_filter():
    grid = Grid(nx=96, nv=96, x_max=3.0, v_max=5.0)  # coarse: this checks the wiring, not the filter
    tb = S.SpringTestbed(grid=grid)
    ep = tb.sample(2, 8, np.random.default_rng(5))
    p = tb.posterior(ep.tokens, ep.actions)
    ref = GridFilter(E.EnvConfig(), grid).filter(ep.tokens, ep.actions)[0]
    assert p.shape == (2, 96, 96) and np.array_equal(p, ref)
    np.testing.assert_allclose(p.sum(axis=(1, 2)), 1, atol=1e-12)


def test_diagnostic_runs_and_returns_shares():
    d = S.diagnostic(n=300, seed=0)
    assert d["n"] == 300
    for k in ("class_balance", "majority_accuracy", "last_token_accuracy", "last_tokens_accuracy"):
        assert 0 <= d[k] <= 1, k
