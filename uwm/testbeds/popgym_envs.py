"""POPGym's position-only CartPole and Pendulum as testbeds.

POPGym (Morad et al., 2023) makes Gymnasium's classic-control tasks partially observed by
dropping the velocities from the observation: `PositionOnlyCartPole{Easy,Medium,Hard}` show
the cart position and pole angle, `PositionOnlyPendulum{Easy,Medium,Hard}` the cosine and sine
of the angle. Those are standard partially observed environments the package did not write,
so the paper's protocol can be run on dynamics nobody here tuned. The adapters step POPGym's
own classes (nothing of their physics is re-implemented) and put what they return into the
spring's conventions (`uwm.testbeds.base`):

- **the policy** is uniformly random and recorded: every action index is drawn from the
  generator given to `sample`, as the spring's are (`uwm.env.sample_actions`), and one more
  draw seeds the environment's own reset generator, so a seed fixes the whole batch.
- **hidden state** is the underlying Gymnasium environment's `state` after each step
  (float64): (x, ẋ, θ, θ̇) for CartPole; (θ wrapped to [−π, π), θ̇) for the Pendulum.
- **tokens** bin the observation POPGym returns (float32) by a fixed rule (each config says
  which), masked on the spring's stride.
- **the levels** Easy, Medium and Hard differ in POPGym only by the maximum episode length
  (CartPole 200, 400, 600 steps; Pendulum 200, 150, 100), which matters for an agent's return
  and not for a window of 20 steps from reset: the levels give the same episodes here
  (`tests/testbeds/test_popgym_envs.py` checks it). A window longer than the level's maximum
  length is refused.
"""
from __future__ import annotations

import functools
import logging
import warnings
from dataclasses import dataclass

import numpy as np
from popgym.envs import position_only_cartpole as _cartpole
from popgym.envs import position_only_pendulum as _pendulum

from ..alphabet import Alphabet
from .base import HORIZON, T_NOW, Bins, Episodes, NestedBins, Schedule, leakage, mask_unobserved, splice

log = logging.getLogger(__name__)

LEVELS = ("Easy", "Medium", "Hard")
TERMINATIONS = ("continue", "reject")
CALIBRATION_SEED = 20261230
"""Seeds CartPole's calibration sample; disjoint from every training, evaluation and validation
seed of the package."""
_SEED_HIGH = 2**63 - 1


def _check_level(level: str) -> None:
    if level not in LEVELS:
        raise ValueError(f"unknown level {level!r}; choose one of {', '.join(LEVELS)}")


def _env_seed(rng: np.random.Generator) -> int:
    return int(rng.integers(0, _SEED_HIGH))


def _check_length(env, T: int) -> None:
    if T > env.max_episode_length:
        raise ValueError(f"{type(env).__name__} episodes end after {env.max_episode_length} steps; "
                         f"a window of {T} steps is longer")


# -- CartPole -----------------------------------------------------------------------------------
@dataclass(frozen=True)
class CartPoleConfig(Schedule):
    """POPGym's PositionOnlyCartPole under a uniformly random policy (choices ours)."""

    level: str = "Easy"
    """POPGym's level: Easy, Medium or Hard (the same episodes at our lengths: module docstring)"""
    termination: str = "continue"
    """what happens when the pole passes ±12° or the cart ±2.4 (Gymnasium's termination), which
    a random policy reaches within 20 steps about half the time.
    continue: step on; Gymnasium's equations hold at any angle (the pole keeps falling, the
    cart may leave the track), so every episode is kept and the actions stay independent
    uniform draws, as the protocol's action tests assume; the price is that late steps show a
    falling pole rather than the balancing regime, and `meta["terminated_at"]` says from which
    step on. reject: keep only episodes that never terminate within the window (drawing more
    until n are kept, `meta["acceptance"]`); every state is then inside the thresholds, but the
    kept actions are no longer independent of the state (they are the ones that happened to
    balance), and a counterfactual action sequence may leave the accepted set"""
    bins: tuple[int, int] = (4, 4)
    """cells of cart position × pole angle: 16 tokens plus the mask, the spring's vocabulary.
    The cells are equal-mass under a calibration sample (`calibration_*`: the observations of
    `calibration_episodes` windows of `calibration_len` steps under this config's level and
    termination rule, drawn from `calibration_seed`, pooled over all steps): the cart position
    is cut at its quartiles, then the pole angle at its quartiles within each position cell
    (`base.NestedBins`; the two are strongly correlated). Fixed physical ranges would leave
    most tokens in a few middle cells, the starts lying within ±0.05"""
    stride: int = 3
    """a token every `stride` steps (the spring's; POPGym itself observes every step: 1)"""
    obs_phase: int = 0
    """step t carries a token when t ≡ obs_phase (mod stride)"""
    calibration_seed: int = CALIBRATION_SEED
    """seed of the calibration sample"""
    calibration_episodes: int = 1000
    """episodes in the calibration sample"""
    calibration_len: int = T_NOW + HORIZON + 1
    """steps per calibration episode: the spring's context plus horizon (20)"""
    max_draws: int = 50
    """reject: give up after drawing `max_draws` × n episodes"""

    def __post_init__(self):
        self._check_schedule()
        _check_level(self.level)
        if self.termination not in TERMINATIONS:
            raise ValueError(f"unknown termination {self.termination!r}; choose continue or reject")
        if len(self.bins) != 2 or min(self.bins) < 1:
            raise ValueError(f"bins must be two positive cell counts, got {self.bins}")


class PositionOnlyCartPole:
    """POPGym's PositionOnlyCartPole{level} behind the `Testbed` interface. Actions are
    Gymnasium's: 0 pushes left, 1 pushes right; there is no zero action."""

    name = "cartpole"
    state_names = ("x", "x_dot", "theta", "theta_dot")

    def __init__(self, cfg: CartPoleConfig = CartPoleConfig()):
        self.cfg = cfg
        self._env = getattr(_cartpole, f"PositionOnlyCartPole{cfg.level}")()
        self.bins = calibration_bins(cfg)

    @property
    def n_tokens(self) -> int:
        return self.bins.n_bins + 1

    @property
    def mask_token(self) -> int:
        return self.bins.n_bins

    @property
    def n_actions(self) -> int:
        return int(self._env.action_space.n)

    @property
    def a0(self) -> None:
        return None

    def observed(self, t) -> np.ndarray:
        return self.cfg.observed(t)

    def sample(self, n: int, T: int, rng: np.random.Generator) -> Episodes:
        obs, state, actions, term, acceptance = _draw_cartpole(self._env, self.cfg, n, T, rng)
        observed = np.broadcast_to(self.observed(np.arange(T)), (n, T)).copy()
        return Episodes(tokens=mask_unobserved(self.tokenise(obs), observed, self.mask_token),
                        actions=actions, state=state, observed=observed,
                        meta={"terminated_at": term, "acceptance": acceptance, "obs": obs})

    @property
    def alphabet(self) -> Alphabet:
        """Action values −1 (push left) and +1 (push right); index 0 pads the first step."""
        return Alphabet(self.n_tokens, (-1.0, 1.0), 0)

    def counterfactual(self, ep: Episodes, t: int, actions: np.ndarray,
                       rng: np.random.Generator) -> Episodes:
        """Gymnasium's equations stepped from the true state s_t under the (n, k) `actions`
        (deterministic: `rng` is not drawn from). The continuation follows the physics past any
        threshold under both termination rules: `reject` selects the sampled windows, and a
        counterfactual future is not a sample (`CartPoleConfig.termination`)."""
        n, k = actions.shape
        obs, state = _continue(self._env, ep.state[:, t], actions, lambda a: int(a), 4)
        observed = np.broadcast_to(self.observed(np.arange(t + 1, t + k + 1)), (n, k))
        return splice(ep, t, actions, mask_unobserved(self.tokenise(obs), observed, self.mask_token),
                      state, observed)

    def tokenise(self, obs: np.ndarray) -> np.ndarray:
        """Tokens of observations (..., 2) = (cart position, pole angle), by the calibrated cells."""
        return self.bins(obs)

    def posterior(self, tokens: np.ndarray, actions: np.ndarray) -> None:
        """None: the cart-pole has no exact belief here (nonlinear dynamics, binned positions)."""
        return None


def _continue(env, start: np.ndarray, actions: np.ndarray, control, d: int):
    """Observations (n, k, 2) and states (n, k, d) of a POPGym environment set to each state of
    `start` (n, d) and stepped under its row of `actions` (n, k) (`control` turns an index into
    what `env.step` takes)."""
    n, k = actions.shape
    obs, state = np.empty((n, k, 2), dtype=np.float32), np.empty((n, k, d))
    if not hasattr(env, "num_steps"):
        env.reset(seed=0)  # POPGym counts steps from a reset; the state is overwritten below
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*already returned terminated")
        for i in range(n):
            env.state = np.array(start[i], dtype=np.float64)
            env.num_steps = 0
            for j in range(k):
                obs[i, j], *_ = env.step(control(actions[i, j]))
                state[i, j] = env.state
    return obs, state


def _simulate_cartpole(env, n: int, T: int, rng: np.random.Generator):
    """Raw observations (n, T, 2) float32, states (n, T, 4), actions (n, T) and the first
    step whose state is past a threshold (T if none), before any binning."""
    _check_length(env, T)
    seed = _env_seed(rng)
    actions = rng.integers(0, int(env.action_space.n), (n, T), dtype=np.int64)
    obs = np.empty((n, T, 2), dtype=np.float32)
    state = np.empty((n, T, 4))
    terminated_at = np.full(n, T, dtype=np.int64)
    with warnings.catch_warnings():
        # stepping past termination is the `continue` rule's choice, not an accident
        warnings.filterwarnings("ignore", message=".*already returned terminated")
        for i in range(n):
            obs[i, 0], _ = env.reset(seed=seed if i == 0 else None)
            state[i, 0] = env.state
            for t in range(1, T):
                obs[i, t], _, terminated, _, _ = env.step(int(actions[i, t - 1]))
                state[i, t] = env.state
                if terminated and terminated_at[i] == T:
                    terminated_at[i] = t
    return obs, state, actions, terminated_at


def _draw_cartpole(env, cfg: CartPoleConfig, n: int, T: int, rng: np.random.Generator):
    """`_simulate_cartpole` under the config's termination rule, and the acceptance share."""
    if cfg.termination == "continue":
        return (*_simulate_cartpole(env, n, T, rng), 1.0)
    parts, kept, drawn = [], 0, 0
    while kept < n:
        if drawn >= cfg.max_draws * n:
            raise RuntimeError(f"reject: only {kept} of {drawn} CartPole episodes stayed up for "
                               f"{T} steps; shorten the window or use termination='continue'")
        m = max(16, 2 * (n - kept))  # about twice what is missing: a random policy keeps ~half
        obs, state, actions, term = _simulate_cartpole(env, m, T, rng)
        ok = term == T
        parts.append((obs[ok], state[ok], actions[ok], term[ok]))
        kept, drawn = kept + int(ok.sum()), drawn + m
    log.debug("cartpole reject: kept %d of %d episodes of %d steps", kept, drawn, T)
    obs, state, actions, term = (np.concatenate(p)[:n] for p in zip(*parts))
    return obs, state, actions, term, kept / drawn


@functools.lru_cache(maxsize=16)
def calibration_bins(cfg: CartPoleConfig) -> NestedBins:
    """The quantile cells of `CartPoleConfig.bins`, from the config's calibration sample."""
    env = getattr(_cartpole, f"PositionOnlyCartPole{cfg.level}")()
    obs = _draw_cartpole(env, cfg, cfg.calibration_episodes, cfg.calibration_len,
                         np.random.default_rng(cfg.calibration_seed))[0]
    return NestedBins.quantile(obs.reshape(-1, 2), cfg.bins)


# -- Pendulum -----------------------------------------------------------------------------------
@dataclass(frozen=True)
class PendulumConfig(Schedule):
    """POPGym's PositionOnlyPendulum under a uniformly random policy (choices ours)."""

    level: str = "Easy"
    """POPGym's level: Easy, Medium or Hard (the same episodes at our lengths: module docstring)"""
    n_bins: int = 16
    """equal arcs of the angle θ = atan2(sin, cos) over [−π, π): a fixed physical range, since
    the angle lives on a circle and its start is uniform on it (16 bins plus the mask: the
    spring's vocabulary)"""
    n_torques: int = 5
    """the action alphabet: torques evenly spaced from −max_torque to +max_torque (Gymnasium's
    ±2), so 5 gives −2, −1, 0, 1, 2, the spring's five actions with index 2 the zero torque.
    The policy draws an index and the environment gets exactly that torque: there is no
    continuous torque to bin"""
    stride: int = 3
    """a token every `stride` steps (the spring's; POPGym itself observes every step: 1)"""
    obs_phase: int = 0
    """step t carries a token when t ≡ obs_phase (mod stride)"""

    def __post_init__(self):
        self._check_schedule()
        _check_level(self.level)
        if self.n_bins < 2 or self.n_torques < 2:
            raise ValueError("the Pendulum needs at least two angle bins and two torques")


def wrap_angle(theta: np.ndarray) -> np.ndarray:
    """Angles in [−π, π)."""
    return (np.asarray(theta) + np.pi) % (2 * np.pi) - np.pi


class PositionOnlyPendulum:
    """POPGym's PositionOnlyPendulum{level} behind the `Testbed` interface. θ = 0 is upright
    (Gymnasium's convention); the environment never terminates."""

    name = "pendulum"
    state_names = ("theta", "theta_dot")

    def __init__(self, cfg: PendulumConfig = PendulumConfig()):
        self.cfg = cfg
        self._env = getattr(_pendulum, f"PositionOnlyPendulum{cfg.level}")()
        high = float(self._env.max_torque)
        self.torques = np.linspace(-high, high, cfg.n_torques)
        self.bins = Bins.uniform([(-np.pi, np.pi)], [cfg.n_bins])

    @property
    def n_tokens(self) -> int:
        return self.cfg.n_bins + 1

    @property
    def mask_token(self) -> int:
        return self.cfg.n_bins

    @property
    def n_actions(self) -> int:
        return self.cfg.n_torques

    @property
    def a0(self) -> int | None:
        return self.cfg.n_torques // 2 if self.cfg.n_torques % 2 else None

    def observed(self, t) -> np.ndarray:
        return self.cfg.observed(t)

    def sample(self, n: int, T: int, rng: np.random.Generator) -> Episodes:
        env = self._env
        _check_length(env, T)
        seed = _env_seed(rng)
        actions = rng.integers(0, self.n_actions, (n, T), dtype=np.int64)
        torque = self.torques.astype(np.float32)[actions]
        obs = np.empty((n, T, 2), dtype=np.float32)
        state = np.empty((n, T, 2))
        for i in range(n):
            obs[i, 0], _ = env.reset(seed=seed if i == 0 else None)
            state[i, 0] = env.state
            for t in range(1, T):
                obs[i, t], *_ = env.step(torque[i, t - 1 : t])
                state[i, t] = env.state
        state[..., 0] = wrap_angle(state[..., 0])
        observed = np.broadcast_to(self.observed(np.arange(T)), (n, T)).copy()
        return Episodes(tokens=mask_unobserved(self.tokenise(obs), observed, self.mask_token),
                        actions=actions, state=state, observed=observed, meta={"obs": obs})

    @property
    def alphabet(self) -> Alphabet:
        """Action values: the torques themselves (−2 … 2 by default); the zero torque pads."""
        return Alphabet(self.n_tokens, tuple(float(u) for u in self.torques),
                        0 if self.a0 is None else self.a0)

    def counterfactual(self, ep: Episodes, t: int, actions: np.ndarray,
                       rng: np.random.Generator) -> Episodes:
        """The pendulum stepped from the true state s_t under the (n, k) torque indices
        (deterministic: `rng` is not drawn from)."""
        n, k = actions.shape
        torque = self.torques.astype(np.float32)
        obs, state = _continue(self._env, ep.state[:, t], actions, lambda a: torque[a : a + 1], 2)
        state[..., 0] = wrap_angle(state[..., 0])
        observed = np.broadcast_to(self.observed(np.arange(t + 1, t + k + 1)), (n, k))
        return splice(ep, t, actions, mask_unobserved(self.tokenise(obs), observed, self.mask_token),
                      state, observed)

    def tokenise(self, obs: np.ndarray) -> np.ndarray:
        """Tokens of observations (..., 2) = (cos θ, sin θ): the arc of θ."""
        obs = np.asarray(obs, dtype=np.float64)
        return self.bins(np.arctan2(obs[..., 1], obs[..., 0])[..., None])

    def posterior(self, tokens: np.ndarray, actions: np.ndarray) -> None:
        """None: no exact belief is computed for the pendulum."""
        return None


# -- the leakage diagnostic ---------------------------------------------------------------------
def diagnostic(cfg: CartPoleConfig | PendulumConfig = CartPoleConfig(), n: int = 2000, seed: int = 0,
               label: str = "theta_dot", t_now: int = T_NOW, horizon: int = HORIZON) -> dict:
    """Balance and leakage of the hidden label 1[`label`_{t+K} > 0] (a state column; by default
    the angular velocity, the counterpart of the spring's v) on n episodes of t+K+1 steps
    drawn from `seed`. CartPole's also reports the share of episodes that pass a threshold
    within the window (`terminated`)."""
    tb = PositionOnlyCartPole(cfg) if isinstance(cfg, CartPoleConfig) else PositionOnlyPendulum(cfg)
    t, K = t_now, horizon
    ep = tb.sample(n, t + K + 1, np.random.default_rng(seed))
    col = tb.state_names.index(label)
    out = leakage(tb, ep, ep.state[:, t + K, col] > 0, t_now=t)
    out["label"] = label
    if "terminated_at" in ep.meta:
        out["terminated"] = float((ep.meta["terminated_at"] < ep.T).mean())
    return out

