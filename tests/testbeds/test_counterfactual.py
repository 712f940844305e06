"""Each testbed's counterfactual Sim(s_t, ã), and the action conditions for any alphabet."""
import numpy as np
import pytest

from uwm import env as E
from uwm import testbeds
from uwm.testbeds import base
from uwm.testbeds.ring import RingConfig, RingWalker

T_NOW, K = base.T_NOW, base.HORIZON


@pytest.mark.parametrize("name", ["cartpole", "cartpole_reject", "pendulum"])
def test_the_true_actions_continue_a_deterministic_testbed_as_sampled(name):
    """POPGym's CartPole and Pendulum are deterministic: set to s_t and stepped under the sampled
    actions, they give back the sampled future, tokens and states."""
    tb = testbeds.get(name)
    ep = tb.sample(12, T_NOW + K + 1, np.random.default_rng(5))
    cf = tb.counterfactual(ep, T_NOW, ep.actions[:, T_NOW : T_NOW + K], np.random.default_rng(0))
    assert np.array_equal(cf.tokens, ep.tokens) and np.array_equal(cf.observed, ep.observed)
    np.testing.assert_allclose(cf.state, ep.state, rtol=0, atol=1e-12)
    assert np.array_equal(cf.actions[:, : T_NOW + K], ep.actions[:, : T_NOW + K])
    base.validate(tb, cf)


def test_other_actions_change_the_future_and_keep_the_past():
    tb = testbeds.get("pendulum")
    ep = tb.sample(16, T_NOW + 1, np.random.default_rng(1))
    a = np.full((16, K), tb.n_actions - 1)
    cf = tb.counterfactual(ep, T_NOW, a, np.random.default_rng(0))
    assert cf.T == T_NOW + K + 1 and np.array_equal(cf.tokens[:, : T_NOW + 1], ep.tokens)
    assert np.array_equal(cf.actions[:, T_NOW : T_NOW + K], a)
    b = tb.counterfactual(ep, T_NOW, np.zeros((16, K), dtype=np.int64), np.random.default_rng(0))
    assert (cf.state[:, -1, 1] > b.state[:, -1, 1]).all()  # the largest torque against the smallest


def test_the_ring_without_noise_continues_as_sampled():
    tb = RingWalker(RingConfig(slip=0.0, obs_noise=0.0))
    ep = tb.sample(20, T_NOW + K + 1, np.random.default_rng(2))
    cf = tb.counterfactual(ep, T_NOW, ep.actions[:, T_NOW : T_NOW + K], np.random.default_rng(9))
    assert np.array_equal(cf.tokens, ep.tokens) and np.array_equal(cf.state, ep.state)
    assert np.array_equal(cf.meta["position"], ep.meta["position"])


def test_the_rings_continuation_moves_by_the_action_up_to_one_slip():
    tb = testbeds.get("ring")
    ep = tb.sample(400, T_NOW + 1, np.random.default_rng(3))
    a = np.random.default_rng(4).integers(0, tb.n_actions, (400, K))
    cf = tb.counterfactual(ep, T_NOW, a, np.random.default_rng(5))
    pos = cf.meta["position"][:, T_NOW:]
    step = (np.diff(pos, axis=1) - np.asarray(tb.cfg.moves)[a] + 1) % tb.cfg.n_cells - 1
    assert set(np.unique(step)) <= {-1, 0, 1} and 0 < (step != 0).mean() < 2 * tb.cfg.slip
    base.validate(tb, cf)


def test_the_spring_adapters_continuation_is_uwm_envs():
    tb = testbeds.get("spring")
    ep = tb.sample(8, T_NOW + 1, np.random.default_rng(6))
    a = np.random.default_rng(7).integers(0, E.N_ACTIONS, (8, K))
    cf = tb.counterfactual(ep, T_NOW, a, np.random.default_rng(8))
    b = E.counterfactual(tb.env, tb.as_batch(ep), T_NOW, a, np.random.default_rng(8))
    assert np.array_equal(cf.tokens, b.tokens) and np.array_equal(cf.state[..., 0], b.x)


def test_action_conditions_for_any_alphabet():
    rng = np.random.default_rng(0)
    a = rng.integers(0, 2, (50, K))
    assert base.perturbed_actions("none", a, rng, 2, None) is None  # CartPole: the condition does not exist
    assert (base.perturbed_actions("none", a, rng, 3, 1) == 1).all()
    wrong = base.perturbed_actions("wrong", a, rng, 3, 1)
    assert wrong.shape == a.shape and set(np.unique(wrong)) <= {0, 1, 2}
    rows = np.arange(50)[:, None] * np.ones((1, K), dtype=np.int64)  # every row distinct
    shuffled = base.perturbed_actions("shuffled_batch", rows, rng, 50, None)
    assert not (shuffled[:, 0] == rows[:, 0]).any() and sorted(shuffled[:, 0]) == list(range(50))
    assert np.array_equal(base.perturbed_actions("correct", a, rng, 2, None), a)
    with pytest.raises(ValueError, match="unknown action condition 'negated'"):
        base.perturbed_actions("negated", a, rng, 2, None)


def test_a_testbed_by_name():
    assert testbeds.get("cartpole_reject").cfg.termination == "reject"
    assert testbeds.get("cartpole").cfg.termination == "continue"
    assert testbeds.get("ring") is testbeds.get("ring")
    with pytest.raises(ValueError, match="unknown testbed"):
        testbeds.get("moon")
    for name in testbeds.NAMES:
        assert isinstance(testbeds.get(name), base.Testbed)
