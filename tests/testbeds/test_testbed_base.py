"""The testbed contract: the binning rule, the episode checks (and that they catch broken
episodes), the last-observed-token index, the leakage diagnostic, and that every testbed
satisfies the protocol."""
import numpy as np
import pytest

from uwm import env as E
from uwm.testbeds import base
from uwm.testbeds import popgym_envs as P
from uwm.testbeds import ring as R
from uwm.testbeds import spring as S


def test_uniform_bins_follow_the_spring_tokeniser():
    cfg = E.EnvConfig()
    bins = base.Bins.uniform([(-cfg.bin_range, cfg.bin_range)], [cfg.n_bins])
    x = np.random.default_rng(0).uniform(-3, 3, (4, 30))
    every = E.EnvConfig(stride=1)
    np.testing.assert_array_equal(bins(x[..., None]), E.tokenize(every, x))
    assert bins.n_bins == cfg.n_bins


def test_product_bins_are_mixed_radix_and_clip_to_the_edge_cells():
    bins = base.Bins(((0.0,), (-1.0, 1.0)))  # 2 × 3 cells
    assert bins.shape == (2, 3) and bins.n_bins == 6
    obs = np.array([[-5, -5], [-5, 0], [5, 0], [5, 9], [0.0, 1.0]])
    np.testing.assert_array_equal(bins(obs), [0, 1, 4, 5, 5])  # a value on an edge goes up
    with pytest.raises(ValueError, match="dimensions"):
        bins(np.zeros((3, 1)))
    with pytest.raises(ValueError, match="strictly increasing"):
        base.Bins(((1.0, 0.0),))


def test_quantile_bins_share_the_calibration_sample_equally():
    sample = np.random.default_rng(1).normal(size=(40000, 2)) * [1, 5]
    bins = base.Bins.quantile(sample, (4, 2))
    counts = np.bincount(bins(sample), minlength=bins.n_bins) / len(sample)
    np.testing.assert_allclose(counts, 1 / 8, atol=0.01)
    np.testing.assert_allclose(bins.edges[1], [0.0], atol=0.1)


def test_nested_bins_agree_with_product_bins_on_shared_edges():
    flat = base.Bins(((0.0,), (-1.0, 1.0)))
    nested = base.NestedBins((((0.0,),), ((-1.0, 1.0), (-1.0, 1.0))))
    obs = np.random.default_rng(2).normal(size=(500, 2)) * 2
    np.testing.assert_array_equal(nested(obs), flat(obs))
    assert nested.shape == (2, 3) and nested.n_bins == 6
    with pytest.raises(ValueError, match="one row"):
        base.NestedBins((((0.0,),), ((-1.0, 1.0),)))
    with pytest.raises(ValueError, match="strictly increasing"):
        base.NestedBins((((0.0,),), ((1.0, -1.0), (-1.0, 1.0))))


def test_nested_quantile_cells_are_equal_where_product_cells_are_not():
    """On correlated dimensions the marginal quantiles leave cells nearly empty (the check can
    fail); the conditional quantiles fill each cell equally, on the sample and off it."""
    rng = np.random.default_rng(3)
    x = rng.normal(size=20000)
    sample = np.stack([x, -0.95 * x + 0.3 * rng.normal(size=20000)], -1)
    product = base.Bins.quantile(sample, (4, 4))
    nested = base.NestedBins.quantile(sample, (4, 4))
    share = lambda bins, s: np.bincount(bins(s), minlength=16) / len(s)  # noqa: E731
    assert share(product, sample).min() < 0.005
    np.testing.assert_allclose(share(nested, sample), 1 / 16, atol=2e-3)
    x2 = rng.normal(size=20000)
    fresh = np.stack([x2, -0.95 * x2 + 0.3 * rng.normal(size=20000)], -1)
    np.testing.assert_allclose(share(nested, fresh), 1 / 16, atol=0.012)
    with pytest.raises(ValueError, match="cannot be cut"):
        base.NestedBins.quantile(sample[:6], (2, 4))


TESTBEDS = {"spring": S.SpringTestbed, "ring": R.RingWalker, "cartpole": P.PositionOnlyCartPole,
            "pendulum": P.PositionOnlyPendulum}


@pytest.mark.parametrize("name", TESTBEDS)
def test_every_testbed_keeps_the_contract(name):
    tb = TESTBEDS[name]()
    assert tb.name == name
    assert isinstance(tb, base.Testbed)
    assert tb.mask_token == tb.n_tokens - 1
    assert tb.a0 is None or 0 <= tb.a0 < tb.n_actions
    ep = tb.sample(6, 20, np.random.default_rng(0))
    base.validate(tb, ep, 6, 20)
    assert (ep.tokens[:, tb.observed(np.arange(20))] < tb.mask_token).all()


def test_the_episode_checks_catch_broken_episodes():
    tb = R.RingWalker()
    ep = tb.sample(4, 9, np.random.default_rng(0))
    assert base.problems(tb, ep) == []

    def broken(**change):
        return base.Episodes(**{**vars(ep), **change})

    cases = {
        "shape": broken(state=ep.state[..., 0]),
        "dtype": broken(tokens=ep.tokens.astype(float)),
        "tokens outside": broken(tokens=np.where(ep.observed, tb.n_tokens, ep.tokens)),
        "actions outside": broken(actions=ep.actions - 1),
        "mask token": broken(tokens=np.where(ep.observed, ep.tokens, 0)),
        "schedule": broken(observed=np.ones_like(ep.observed), tokens=np.zeros_like(ep.tokens)),
        "finite": broken(state=ep.state * np.nan),
    }
    for what, bad in cases.items():
        found = base.problems(tb, bad)
        assert any(what in p for p in found), (what, found)
    with pytest.raises(ValueError, match="ring: "):
        base.validate(tb, cases["mask token"])
    with pytest.raises(ValueError, match="shape"):
        base.validate(tb, ep, n=5)


def test_last_observed_picks_the_latest_observed_steps_in_order():
    observed = np.array([[1, 0, 0, 1, 0, 0, 1, 0], [1, 1, 0, 1, 0, 1, 0, 1]], dtype=bool)
    np.testing.assert_array_equal(base.last_observed(observed, 6, 2), [[3, 6], [3, 5]])
    np.testing.assert_array_equal(base.last_observed(observed, 7, 1), [[6], [7]])
    with pytest.raises(ValueError, match="fewer than 4"):
        base.last_observed(observed, 6, 4)


def test_leakage_sees_a_label_the_last_token_gives_away():
    """The label copied from a function of the last observed token is read perfectly; a label
    independent of every token is read at chance; both stay in [0, 1]."""
    tb = S.SpringTestbed()
    ep = tb.sample(600, 20, np.random.default_rng(3))
    last = ep.tokens[:, 12]  # stride 3, phase 0: the last token of the context 0…14
    given = base.leakage(tb, ep, last >= 8)
    assert given["last_token_accuracy"] == 1.0
    noise = base.leakage(tb, ep, np.random.default_rng(4).random(600) < 0.5)
    assert abs(noise["last_token_accuracy"] - 0.5) < 0.1 and abs(noise["class_balance"] - 0.5) < 0.1
    for d in (given, noise):
        assert all(0 <= d[k] <= 1 for k in ("class_balance", "majority_accuracy",
                                             "last_token_accuracy", "last_tokens_accuracy"))
    one_class = base.leakage(tb, ep, np.ones(600))
    assert one_class["last_token_accuracy"] == 1.0 and one_class["majority_accuracy"] == 1.0
    with pytest.raises(ValueError, match="0/1"):
        base.leakage(tb, ep, np.full(600, 0.5))
    with pytest.raises(ValueError, match="0/1"):
        base.leakage(tb, ep, np.ones(599))


def test_the_choice_rule_keeps_the_balanced_least_leaking_and_the_first_on_a_tie():
    from uwm.testbeds.base import LEAKAGE_TIE, least_leaking

    def d(balance, acc):
        return {"class_balance": balance, "last_tokens_accuracy": acc}

    assert least_leaking({"a": d(0.5, 0.80), "b": d(0.5, 0.60)}) == "b"
    assert least_leaking({"a": d(0.5, 0.80), "b": d(0.3, 0.50)}) == "a"  # b is unbalanced
    assert least_leaking({"continue": d(0.5, 0.60 + LEAKAGE_TIE / 2), "reject": d(0.5, 0.60)}) == "continue"
    with pytest.raises(ValueError, match="class balance"):
        least_leaking({"a": d(0.9, 0.5)})
