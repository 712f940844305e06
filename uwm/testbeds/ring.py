"""The ring walker: a hidden Markov chain whose belief is known exactly.

A walker sits on one of N cells arranged in a ring. Each action asks for a move (by default
−1, 0 or +1 cell); the move under- or overshoots by one cell with probability `slip` (half
each way), so even "stay" is noisy, as the spring's velocity noise is. Each cell has a colour,
and the colours repeat around the ring except at one landmark cell, so an observation alone
places the walker only up to the pattern's period (aliasing); with probability `obs_noise`
the colour seen is replaced by one drawn uniformly. Tokens are colours, on the spring's stride.

Why this testbed: the filtering belief p(s_t | o_{≤t}, a_{<t}) is the forward algorithm, a
few lines of exact arithmetic (`forward`), so a learned latent can be scored against the true
posterior with no grid and no approximation, and the aliasing sets how much of the belief
must come from integrating actions over time rather than from the last token.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..alphabet import Alphabet
from .base import HORIZON, T_NOW, Episodes, Schedule, leakage, mask_unobserved, splice


@dataclass(frozen=True)
class RingConfig(Schedule):
    """The ring walker (all choices ours)."""

    colours: tuple[int, ...] = (3, 0, 1, 2, 0, 1, 2, 0, 1, 2, 0, 1)
    """colour of each cell; their number is N. Default N = 12: cell 0 is the only cell of
    colour 3 (the landmark) and cells 1…11 repeat 0, 1, 2, so a clean token other than the
    landmark's leaves four (or three) cells possible"""
    moves: tuple[int, ...] = (-1, 0, 1)
    """the move of each action index, in cells (the action alphabet)"""
    slip: float = 0.1
    """probability that a move lands one cell off (slip/2 short, slip/2 long)"""
    obs_noise: float = 0.1
    """probability that the token is a colour drawn uniformly instead of the cell's colour"""
    stride: int = 3
    """a token every `stride` steps (the spring's)"""
    obs_phase: int = 0
    """step t carries a token when t ≡ obs_phase (mod stride) (the spring's default)"""

    def __post_init__(self):
        self._check_schedule()
        if len(self.colours) < 2 or min(self.colours) < 0:
            raise ValueError("a ring needs at least two cells with colours 0, 1, …")
        if set(self.colours) != set(range(max(self.colours) + 1)):
            raise ValueError(f"the colours must be 0…{max(self.colours)}, each used: {self.colours}")
        if not (0 <= self.slip <= 1 and 0 <= self.obs_noise <= 1):
            raise ValueError("slip and obs_noise are probabilities")

    @property
    def n_cells(self) -> int:
        return len(self.colours)

    @property
    def n_colours(self) -> int:
        return max(self.colours) + 1


def transitions(cfg: RingConfig) -> np.ndarray:
    """(n_actions, N, N): P[a, i, j] = p(s_{t+1} = j | s_t = i, a_t = a)."""
    N = cfg.n_cells
    P = np.zeros((len(cfg.moves), N, N))
    i = np.arange(N)
    for a, m in enumerate(cfg.moves):
        for off, p in ((-1, cfg.slip / 2), (0, 1 - cfg.slip), (1, cfg.slip / 2)):
            np.add.at(P[a], (i, (i + m + off) % N), p)  # add: on a tiny ring two offsets can meet
    return P


def emissions(cfg: RingConfig) -> np.ndarray:
    """(N, n_colours): p(o_t = c | s_t = i)."""
    onehot = np.eye(cfg.n_colours)[list(cfg.colours)]
    return (1 - cfg.obs_noise) * onehot + cfg.obs_noise / cfg.n_colours


def forward(cfg: RingConfig, tokens: np.ndarray, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The forward algorithm, normalised at every step: the filtering beliefs
    p(s_t | o_{≤t}, a_{<t}) of shape (n, T, N), and each sequence's log-likelihood
    log p(o_{≤T−1} | a) of shape (n,). The prior is uniform over the cells; a masked token
    (`n_colours`) carries no likelihood."""
    tokens, actions = np.asarray(tokens), np.asarray(actions)
    n, T = tokens.shape
    if tokens.min() < 0 or tokens.max() > cfg.n_colours:
        raise ValueError(f"tokens must be in 0…{cfg.n_colours} (the last is the mask)")
    if T > 1 and (actions.shape[0] != n or actions.shape[1] < T - 1):
        raise ValueError(f"actions must be (n, ≥ T−1) = ({n}, ≥ {T - 1}), got {actions.shape}")
    P = transitions(cfg)
    lik = np.vstack([emissions(cfg).T, np.ones(cfg.n_cells)])  # row per token, the mask last
    b = np.full((n, cfg.n_cells), 1 / cfg.n_cells)
    out = np.empty((n, T, cfg.n_cells))
    loglik = np.zeros(n)
    for t in range(T):
        if t > 0:
            b = np.einsum("ni,nij->nj", b, P[actions[:, t - 1]])
        b = b * lik[tokens[:, t]]
        z = b.sum(1)
        loglik += np.log(z)
        b = b / z[:, None]
        out[:, t] = b
    return out, loglik


def predict(cfg: RingConfig, belief: np.ndarray, actions: np.ndarray) -> np.ndarray:
    """The belief (n, N) carried forward blind under (n, k) actions: p(s_{t+k} | o_{≤t}, a)."""
    P = transitions(cfg)
    for j in range(actions.shape[1]):
        belief = np.einsum("ni,nij->nj", belief, P[actions[:, j]])
    return belief


class RingWalker:
    """The ring walker behind the `Testbed` interface."""

    name = "ring"
    state_names = ("position",)

    def __init__(self, cfg: RingConfig = RingConfig()):
        self.cfg = cfg

    @property
    def n_tokens(self) -> int:
        return self.cfg.n_colours + 1

    @property
    def mask_token(self) -> int:
        return self.cfg.n_colours

    @property
    def n_actions(self) -> int:
        return len(self.cfg.moves)

    @property
    def a0(self) -> int | None:
        return self.cfg.moves.index(0) if 0 in self.cfg.moves else None

    def observed(self, t) -> np.ndarray:
        return self.cfg.observed(t)

    def sample(self, n: int, T: int, rng: np.random.Generator) -> Episodes:
        """Draws, in this order: the start cells (uniform), the actions (uniform), the slips,
        which tokens are noise, and the noise colours."""
        c = self.cfg
        s = np.empty((n, T), dtype=np.int64)
        s[:, 0] = rng.integers(0, c.n_cells, n)
        actions = rng.integers(0, self.n_actions, (n, T), dtype=np.int64)
        u = rng.random((n, max(T - 1, 0)))
        slip = (u >= 1 - c.slip / 2).astype(np.int64) - (u < c.slip / 2)
        moves = np.asarray(c.moves)[actions[:, : T - 1]] + slip
        for t in range(1, T):
            s[:, t] = (s[:, t - 1] + moves[:, t - 1]) % c.n_cells
        noisy = rng.random((n, T)) < c.obs_noise
        colour = np.where(noisy, rng.integers(0, c.n_colours, (n, T)), np.asarray(c.colours)[s])
        observed = np.broadcast_to(c.observed(np.arange(T)), (n, T)).copy()
        return Episodes(tokens=mask_unobserved(colour, observed, self.mask_token), actions=actions,
                        state=s[..., None].astype(np.float64), observed=observed,
                        meta={"position": s})

    @property
    def alphabet(self) -> Alphabet:
        """Tokens: the colours and the mask; action values: the moves in cells."""
        return Alphabet(self.n_tokens, tuple(float(m) for m in self.cfg.moves),
                        0 if self.a0 is None else self.a0)

    def counterfactual(self, ep: Episodes, t: int, actions: np.ndarray,
                       rng: np.random.Generator) -> Episodes:
        """Steps ≤ t of `ep`, then the walk from the true cell s_t under the (n, k) `actions`,
        with fresh slips and token noise from `rng` (drawn in `sample`'s order)."""
        c, (n, k) = self.cfg, actions.shape
        u = rng.random((n, k))
        slip = (u >= 1 - c.slip / 2).astype(np.int64) - (u < c.slip / 2)
        steps = np.cumsum(np.asarray(c.moves)[actions] + slip, 1)
        s = (ep.meta["position"][:, t, None] + steps) % c.n_cells
        noisy = rng.random((n, k)) < c.obs_noise
        colour = np.where(noisy, rng.integers(0, c.n_colours, (n, k)), np.asarray(c.colours)[s])
        observed = np.broadcast_to(c.observed(np.arange(t + 1, t + k + 1)), (n, k))
        return splice(ep, t, actions, mask_unobserved(colour, observed, self.mask_token),
                      s[..., None].astype(np.float64), observed,
                      meta={"position": np.concatenate([ep.meta["position"][:, : t + 1], s], 1)})

    def tokenise(self, obs: np.ndarray) -> np.ndarray:
        """Colours are already tokens: checked and returned as int64."""
        obs = np.asarray(obs)
        if not np.isin(obs, np.arange(self.cfg.n_colours)).all():
            raise ValueError(f"ring observations are colours 0…{self.cfg.n_colours - 1}")
        return obs.astype(np.int64)

    def posterior(self, tokens: np.ndarray, actions: np.ndarray) -> np.ndarray:
        """p(s_{T−1} | o, a): the exact belief over the N cells at the last step, (n, N)."""
        return forward(self.cfg, tokens, actions)[0][:, -1]


def half_label(cfg: RingConfig, position: np.ndarray) -> np.ndarray:
    """The diagnostic's hidden label: 1 when the walker is in cells 0 … N/2 − 1."""
    return (np.asarray(position) < cfg.n_cells // 2).astype(np.int64)


def diagnostic(cfg: RingConfig = RingConfig(), n: int = 2000, seed: int = 0,
               t_now: int = T_NOW, horizon: int = HORIZON) -> dict:
    """Balance and leakage of 1[s_{t+K} in the first half of the ring] on n episodes of
    t+K+1 steps drawn from `seed`; and, since the belief is exact here, the held-out accuracy
    of the Bayes-optimal answer from o_{≤t} and a_{≤t+K−1} (the ceiling of any model on this
    label: `posterior_accuracy`)."""
    tb = RingWalker(cfg)
    t, K = t_now, horizon
    ep = tb.sample(n, t + K + 1, np.random.default_rng(seed))
    labels = half_label(cfg, ep.meta["position"][:, t + K])
    out = leakage(tb, ep, labels, t_now=t)
    belief = predict(cfg, forward(cfg, ep.tokens[:, : t + 1], ep.actions[:, :t])[0][:, -1],
                     ep.actions[:, t : t + K])
    p_first = belief[:, : cfg.n_cells // 2].sum(1)
    half = n // 2
    out["posterior_accuracy"] = float(((p_first[half:] > 0.5) == labels[half:]).mean())
    return out
