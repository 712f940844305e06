"""POPGym's position-only CartPole and Pendulum as testbeds: the classes wrapped are POPGym's,
the recorded state is the one behind each observation, sampling is deterministic, the
termination rules do what they say, and the levels give the same windows."""
import numpy as np
import pytest
from popgym.envs import position_only_cartpole, position_only_pendulum

from uwm.testbeds import base
from uwm.testbeds import popgym_envs as P

THETA_MAX = 12 * 2 * np.pi / 360  # Gymnasium's CartPole thresholds
X_MAX = 2.4


@pytest.fixture(scope="module")
def cartpole():
    return P.PositionOnlyCartPole()


def test_the_wrapped_classes_are_popgyms(cartpole):
    assert isinstance(cartpole._env, position_only_cartpole.PositionOnlyCartPoleEasy)
    for level in P.LEVELS:
        cart = P.PositionOnlyCartPole(P.CartPoleConfig(level=level, calibration_episodes=50))
        assert type(cart._env).__name__ == f"PositionOnlyCartPole{level}"
        assert isinstance(P.PositionOnlyPendulum(P.PendulumConfig(level=level))._env,
                          getattr(position_only_pendulum, f"PositionOnlyPendulum{level}"))
    with pytest.raises(ValueError, match="level"):
        P.CartPoleConfig(level="Extreme")


def test_cartpole_observations_are_the_positions_of_the_recorded_state(cartpole):
    ep = cartpole.sample(8, 20, np.random.default_rng(0))
    obs = ep.meta["obs"]
    np.testing.assert_array_equal(obs, ep.state[..., [0, 2]].astype(np.float32))
    np.testing.assert_array_equal(ep.tokens[ep.observed], cartpole.tokenise(obs)[ep.observed])
    # the velocities are the ones the Euler step used: x_{t+1} = x_t + τ ẋ_t
    x, x_dot = ep.state[..., 0], ep.state[..., 1]
    np.testing.assert_allclose(x[:, 1:], x[:, :-1] + 0.02 * x_dot[:, :-1], atol=1e-12)
    assert not np.allclose(x[:, 1:], x[:, :-1] + 0.02 * x_dot[:, 1:], atol=1e-6)  # not the new ẋ


def test_cartpole_sampling_is_deterministic(cartpole):
    a = cartpole.sample(6, 20, np.random.default_rng(3))
    b = cartpole.sample(6, 20, np.random.default_rng(3))
    c = cartpole.sample(6, 20, np.random.default_rng(4))
    for f in ("tokens", "actions", "state"):
        np.testing.assert_array_equal(getattr(a, f), getattr(b, f))
    assert not np.array_equal(a.state, c.state)


def test_the_levels_give_the_same_windows():
    rng = lambda: np.random.default_rng(9)  # noqa: E731
    cells = dict(calibration_episodes=50)  # the windows are compared, not the cells
    easy = P.PositionOnlyCartPole(P.CartPoleConfig(**cells)).sample(4, 20, rng())
    hard = P.PositionOnlyCartPole(P.CartPoleConfig(level="Hard", **cells)).sample(4, 20, rng())
    np.testing.assert_array_equal(easy.state, hard.state)
    np.testing.assert_array_equal(easy.tokens, hard.tokens)


def test_continue_steps_past_termination_and_records_where(cartpole):
    ep = cartpole.sample(64, 20, np.random.default_rng(1))
    term = ep.meta["terminated_at"]
    assert 0.2 < (term < 20).mean() < 0.9  # a random policy drops the pole about half the time
    for i in range(ep.n):
        out = (np.abs(ep.state[i, :, 0]) > X_MAX) | (np.abs(ep.state[i, :, 2]) > THETA_MAX)
        assert term[i] == (np.argmax(out) if out.any() else 20)
    assert ep.meta["acceptance"] == 1.0


def test_reject_keeps_only_windows_inside_the_thresholds():
    tb = P.PositionOnlyCartPole(P.CartPoleConfig(termination="reject", calibration_episodes=200))
    ep = tb.sample(32, 20, np.random.default_rng(1))
    base.validate(tb, ep)
    assert (ep.meta["terminated_at"] == 20).all()
    assert (np.abs(ep.state[..., 0]) <= X_MAX).all() and (np.abs(ep.state[..., 2]) <= THETA_MAX).all()
    assert 0.2 < ep.meta["acceptance"] < 0.8
    stingy = P.PositionOnlyCartPole(P.CartPoleConfig(termination="reject", calibration_episodes=50,
                                                     calibration_len=5, max_draws=1))
    with pytest.raises(RuntimeError, match="stayed up"):
        stingy.sample(8, 150, np.random.default_rng(0))


def test_a_window_longer_than_the_level_is_refused():
    with pytest.raises(ValueError, match="150 steps"):
        P.PositionOnlyPendulum(P.PendulumConfig(level="Medium")).sample(1, 151, np.random.default_rng(0))


def test_cartpole_cells_are_calibrated_once_and_share_the_calibration_sample():
    cfg = P.CartPoleConfig(calibration_episodes=300)
    bins = P.calibration_bins(cfg)
    assert P.calibration_bins(cfg) is bins  # cached
    again = P.calibration_bins.__wrapped__(cfg)  # recomputed from its seed: the same cells
    assert again == bins
    other = P.calibration_bins.__wrapped__(P.CartPoleConfig(calibration_episodes=300, calibration_seed=1))
    assert other != bins
    tb = P.PositionOnlyCartPole(cfg)
    assert tb.n_tokens == 17 and tb.mask_token == 16 and tb.a0 is None and tb.n_actions == 2
    held_out = tb.sample(300, 20, np.random.default_rng(2)).meta["obs"].reshape(-1, 2)
    share = np.bincount(tb.tokenise(held_out), minlength=16) / len(held_out)
    assert share.min() > 0.02 and share.max() < 0.15  # about 1/16 each, on other episodes


def test_pendulum_torques_angles_and_tokens():
    tb = P.PositionOnlyPendulum()
    np.testing.assert_array_equal(tb.torques, [-2, -1, 0, 1, 2])
    assert (tb.n_tokens, tb.mask_token, tb.n_actions, tb.a0) == (17, 16, 5, 2)
    ep = tb.sample(8, 20, np.random.default_rng(0))
    base.validate(tb, ep)
    theta, theta_dot = ep.state[..., 0], ep.state[..., 1]
    assert (theta >= -np.pi).all() and (theta < np.pi).all()
    np.testing.assert_allclose(ep.meta["obs"], np.stack([np.cos(theta), np.sin(theta)], -1), atol=1e-6)
    # θ̇_{t+1} = θ̇_t + (3g/2l · sin θ_t + 3/(ml²) · u_t) dt with Gymnasium's g = 10, m = l = 1, dt = 0.05
    u = tb.torques[ep.actions[:, :-1]]
    pred = np.clip(theta_dot[:, :-1] + (15 * np.sin(theta[:, :-1]) + 3 * u) * 0.05, -8, 8)
    np.testing.assert_allclose(theta_dot[:, 1:], pred, atol=1e-5)
    # the arcs of π/8: θ = 0 (upright), θ just below π and just above −π, θ = −1.5
    arcs = tb.tokenise(np.array([[1.0, 0.0], [-1.0, 1e-9], [-1.0, -1e-9], [np.cos(-1.5), np.sin(-1.5)]]))
    np.testing.assert_array_equal(arcs, [8, 15, 0, 4])


def test_pendulum_sampling_is_deterministic():
    tb = P.PositionOnlyPendulum()
    a, b = tb.sample(4, 20, np.random.default_rng(5)), tb.sample(4, 20, np.random.default_rng(5))
    np.testing.assert_array_equal(a.state, b.state)
    np.testing.assert_array_equal(a.tokens, b.tokens)


@pytest.mark.parametrize("cfg", [P.CartPoleConfig(), P.PendulumConfig()], ids=["cartpole", "pendulum"])
def test_diagnostic_runs_and_returns_shares(cfg):
    d = P.diagnostic(cfg, n=120, seed=0)
    for k in ("class_balance", "majority_accuracy", "last_token_accuracy", "last_tokens_accuracy"):
        assert 0 <= d[k] <= 1, k
    assert d["label"] == "theta_dot" and d["n"] == 120
    assert ("terminated" in d) == isinstance(cfg, P.CartPoleConfig)
