"""The spring as a testbed: an adapter over `uwm.env`, which it leaves untouched.

`uwm.env` is hashed into the run cache (`runs.code_version`), so nothing here changes it or
re-implements it: sampling is `env.trajectories`, binning is `env.tokenize`, the belief is the
grid filter of `uwm.posterior`. The adapter only repacks x and v into one state array, so that
the spring and the new testbeds look alike to the code that reads them
(`tests/testbeds/test_spring_testbed.py` checks the arrays are byte-identical to `uwm.env`'s).
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from .. import env as E
from ..posterior import Grid, GridFilter
from ..alphabet import Alphabet
from .base import Episodes, leakage


@dataclass(frozen=True)
class SpringTestbed:
    """The partially observed spring of protocol §1 behind the `Testbed` interface."""

    env: E.EnvConfig = field(default_factory=E.EnvConfig)
    """the simulator's configuration (its fields are documented in `uwm.env.EnvConfig`)"""
    passive: bool = False
    """sample with the zero action everywhere (`env.trajectories(passive=True)`)"""
    grid: Grid = field(default_factory=Grid)
    """the grid of the exact posterior (`uwm.posterior.Grid`)"""

    name = "spring"
    state_names = ("x", "v")

    @property
    def n_tokens(self) -> int:
        return self.env.vocab_size

    @property
    def mask_token(self) -> int:
        return self.env.mask_token

    @property
    def n_actions(self) -> int:
        return E.N_ACTIONS

    @property
    def a0(self) -> int:
        return E.A0

    def observed(self, t) -> np.ndarray:
        return self.env.observed(t)

    def sample(self, n: int, T: int, rng: np.random.Generator) -> Episodes:
        b = E.trajectories(self.env, n, T, rng, passive=self.passive)
        return Episodes(tokens=b.tokens, actions=b.actions, state=np.stack([b.x, b.v], -1),
                        observed=b.tokens != self.env.mask_token)

    @property
    def alphabet(self) -> Alphabet:
        return Alphabet.spring(self.env)

    def counterfactual(self, ep: Episodes, t: int, actions: np.ndarray,
                       rng: np.random.Generator) -> Episodes:
        """`env.counterfactual` (its process noise drawn from `rng`), repacked."""
        b = E.counterfactual(self.env, self.as_batch(ep), t, actions, rng)
        return Episodes(tokens=b.tokens, actions=b.actions, state=np.stack([b.x, b.v], -1),
                        observed=b.tokens != self.env.mask_token)

    def tokenise(self, obs: np.ndarray) -> np.ndarray:
        """Bins of positions x (any shape) by `env.tokenize`'s fixed range (±`bin_range`),
        unmasked: the same call on a schedule that observes every step."""
        obs = np.asarray(obs, dtype=np.float64)
        every = replace(self.env, stride=1, obs_phase=0)
        return E.tokenize(every, np.atleast_1d(obs)).reshape(obs.shape)

    def posterior(self, tokens: np.ndarray, actions: np.ndarray) -> np.ndarray:
        """p(x, v at the last step | tokens, actions): the grid filter's (n, nx, nv) cell masses."""
        return GridFilter(self.env, self.grid).filter(tokens, actions)[0]

    @staticmethod
    def as_batch(ep: Episodes) -> E.Batch:
        """The episodes as the `uwm.env.Batch` the rest of the package reads."""
        return E.Batch(tokens=ep.tokens, actions=ep.actions, x=ep.state[..., 0], v=ep.state[..., 1])


def diagnostic(env: E.EnvConfig = E.EnvConfig(), n: int = 2000, seed: int = 0) -> dict:
    """Balance and leakage of the indicator 1[v_{t+K} > 0] (`env.indicator_set`'s label) on n
    actuated episodes of t+K+1 steps drawn from `seed`."""
    tb = SpringTestbed(env)
    t, K = env.t_now, env.horizon
    ep = tb.sample(n, t + K + 1, np.random.default_rng(seed))
    return leakage(tb, ep, ep.state[:, t + K, 1] > 0, t_now=t)
