"""What a testbed is: the contract between an environment and the paper's protocol.

Every verdict of the package so far comes from one simulator (the spring, `uwm.env`). A testbed
is any partially observed environment that can stand in for it: it samples batches of episodes
in the spring's conventions, so that the models, probes and diagnostics can read them unchanged.

Conventions (those of `uwm.env`):

- **time**: ``s_t`` is the hidden state at step t, the token ``o_t`` is emitted from ``s_t``, and
  the action ``a_t`` moves ``s_t`` to ``s_{t+1}``. An episode of T steps therefore holds T
  states, T tokens and T actions, the last action drawn but not yet applied.
- **tokens**: a vocabulary of `n_tokens` symbols, the last of which (`mask_token =
  n_tokens − 1`) marks an unobserved step. Continuous observations are binned by a fixed rule
  (`Bins`) decided before any run, never fitted to a run's own data.
- **observation schedule**: step t carries a token when ``t ≡ obs_phase (mod stride)``
  (`Schedule`, the rule of `EnvConfig.observed`).
- **actions**: integer indices ``0 … n_actions − 1``; `a0` is the index of the "do nothing"
  action where the environment has one (None where it has not: CartPole always pushes).

A testbed may also give the exact (or a reference) belief over its hidden state
(`Testbed.posterior`), and each testbed module has a `diagnostic` built on `leakage`: the
class balance of a binary hidden label at t+K and how well the last observed tokens alone
predict it (protocol §8, "Balance and leakage").
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np

from ..env import EnvConfig

_SPRING = EnvConfig()
T_NOW = _SPRING.t_now
"""The spring's "now" (the last context step, 14): the diagnostics' default."""
HORIZON = _SPRING.horizon
"""The spring's trained horizon K (5): the diagnostics' default."""
N_LAST = 3
"""How many of the last observed context tokens the leakage readout sees (besides the last one
alone, the package's own diagnostic, `uwm.evaluate.label_diagnostics`)."""


@dataclass
class Episodes:
    """A batch of n episodes of T steps sampled by a testbed."""

    tokens: np.ndarray
    """(n, T) int64 observation tokens, the testbed's `mask_token` on unobserved steps"""
    actions: np.ndarray
    """(n, T) int64 action indices; a_t moves s_t to s_{t+1}, so a_{T−1} is drawn, never applied"""
    state: np.ndarray
    """(n, T, d) float64 hidden state, one column per name of `Testbed.state_names`"""
    observed: np.ndarray
    """(n, T) bool, which steps carry a token (the schedule, per episode)"""
    meta: dict = field(default_factory=dict)
    """testbed-specific extras (e.g. where CartPole would have terminated)"""

    @property
    def n(self) -> int:
        return self.tokens.shape[0]

    @property
    def T(self) -> int:
        return self.tokens.shape[1]


class Schedule:
    """The observation schedule of a frozen config with fields `stride` and `obs_phase`: the
    rule of `EnvConfig.observed`, shared by every testbed config."""

    stride: int
    obs_phase: int

    def _check_schedule(self) -> None:
        if self.stride < 1:
            raise ValueError(f"stride must be at least 1, got {self.stride}")
        if not 0 <= self.obs_phase < self.stride:
            raise ValueError(f"obs_phase must be in 0…{self.stride - 1}, got {self.obs_phase}")

    def observed(self, t):
        """Whether absolute step(s) t carry a token (an int or an array of steps)."""
        return (np.asarray(t) - self.obs_phase) % self.stride == 0


def splice(ep: Episodes, t: int, actions: np.ndarray, tokens: np.ndarray, state: np.ndarray,
           observed: np.ndarray, meta: dict | None = None) -> Episodes:
    """A counterfactual's episodes: steps ≤ t of `ep`, then the k steps a testbed simulated from
    s_t under the (n, k) `actions` (their tokens, states and schedule). The result has t+k+1
    steps, and its actions a_t … a_{t+k−1} are `actions`; the last one, never applied, repeats
    a_{t+k−1} (an action column is always as long as the tokens)."""
    acts = np.concatenate([ep.actions[:, :t], actions, actions[:, -1:]], 1).astype(np.int64)
    return Episodes(tokens=np.concatenate([ep.tokens[:, : t + 1], tokens], 1).astype(np.int64),
                    actions=acts, state=np.concatenate([ep.state[:, : t + 1], state], 1),
                    observed=np.concatenate([ep.observed[:, : t + 1], observed], 1),
                    meta=meta or {})


CONDITIONS = ("correct", "none", "shuffled_batch", "wrong")
"""The action conditions of the testbeds' indicator (protocol §13)."""


def perturbed_actions(kind: str, actions: np.ndarray, rng: np.random.Generator, n_actions: int,
                      a0: int | None) -> np.ndarray | None:
    """`uwm.env.perturbed_actions`'s conditions for any alphabet: correct; none (the "do
    nothing" action throughout; None where the testbed has none: the condition does not exist,
    it is never replaced by another); wrong (a fresh uniform draw); shuffled_batch (another
    example's sequence, a random cyclic shift of the batch, so no example keeps its own)."""
    if kind == "correct":
        return actions.copy()
    if kind == "none":
        return None if a0 is None else np.full_like(actions, a0)
    if kind == "wrong":
        return rng.integers(0, n_actions, actions.shape, dtype=np.int64)
    if kind == "shuffled_batch":
        n = len(actions)
        return actions[(np.arange(n) + rng.integers(1, n)) % n].copy()
    raise ValueError(f"unknown action condition {kind!r}; choose one of {', '.join(CONDITIONS)}")


def mask_unobserved(tokens: np.ndarray, observed: np.ndarray, mask_token: int) -> np.ndarray:
    """Tokens with `mask_token` wherever `observed` (broadcast against tokens) is False."""
    return np.where(observed, tokens, mask_token).astype(np.int64)


class _Cells:
    """What both binnings share: their number of cells and the check of an observation's width."""

    @property
    def n_bins(self) -> int:
        return math.prod(self.shape)

    def _observations(self, obs) -> np.ndarray:
        obs = np.asarray(obs)
        if obs.shape[-1] != len(self.edges):
            raise ValueError(f"observations have {obs.shape[-1]} dimensions, the bins {len(self.edges)}")
        return obs


@dataclass(frozen=True)
class Bins(_Cells):
    """A fixed binning of continuous observations of D dimensions into tokens.

    Each dimension d is cut by its interior edges into ``len(edges[d]) + 1`` cells, with the
    rule of `uwm.env.tokenize`: a value v falls in cell i when edges[i−1] ≤ v < edges[i], and
    values beyond the outer edges fall in the edge cells (clipped, never dropped). The token
    is the cells' mixed-radix index (dimension 0 most significant), so the token alphabet has
    the product of the cell counts. How the edges are chosen is the testbed's rule, written
    down before any run: fixed physical ranges (`uniform`) or quantiles of a calibration sample
    drawn from a seed of its own (`quantile`)."""

    edges: tuple[tuple[float, ...], ...]
    """interior edges per observation dimension, strictly increasing"""

    def __post_init__(self):
        for d, e in enumerate(self.edges):
            if len(e) and not np.all(np.diff(e) > 0):
                raise ValueError(f"the edges of dimension {d} are not strictly increasing: {e}")

    @property
    def shape(self) -> tuple[int, ...]:
        """Cells per dimension."""
        return tuple(len(e) + 1 for e in self.edges)

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        """Tokens (...) of observations (..., D), no masking."""
        obs = self._observations(obs)
        cells = [np.digitize(obs[..., d], np.asarray(e)) for d, e in enumerate(self.edges)]
        return np.ravel_multi_index(cells, self.shape).astype(np.int64)

    @classmethod
    def uniform(cls, ranges, counts) -> "Bins":
        """Equal cells over fixed ranges [(lo, hi), …] (`uwm.env.tokenize`'s rule per dimension)."""
        return cls(tuple(tuple(float(x) for x in np.linspace(lo, hi, n + 1)[1:-1])
                         for (lo, hi), n in zip(ranges, counts, strict=True)))

    @classmethod
    def quantile(cls, sample: np.ndarray, counts) -> "Bins":
        """Cells of equal mass under a calibration sample (m, D): the edges are its k/n quantiles,
        so each token is about equally frequent on data like the sample."""
        sample = np.asarray(sample, dtype=np.float64)
        return cls(tuple(tuple(float(x) for x in np.quantile(sample[:, d], np.arange(1, n) / n))
                         for d, n in enumerate(counts)))


@dataclass(frozen=True)
class NestedBins(_Cells):
    """Cells of equal mass for correlated observations: a k-d partition.

    Dimension 0 is cut by one set of edges; then, inside each cell of the dimensions before
    it, dimension d is cut by edges of its own. Tokens are mixed-radix indices as in `Bins`
    (same cell rule, same clipping), and with the same edges in every row the two agree.
    Quantiles of each dimension alone (`Bins.quantile`) give equal cells only for independent
    dimensions: CartPole's cart position and pole angle are strongly correlated (a push moves
    the cart one way and tips the pole the other), and their product cells hold from under
    0.1 % to 20 % of the observations; `quantile` here splits each cell at the calibration
    sample's conditional quantiles instead."""

    edges: tuple[tuple[tuple[float, ...], ...], ...]
    """edges[d][c]: the interior edges of dimension d inside cell c of dimensions 0…d−1
    (one row for d = 0), each row strictly increasing and of the same length"""

    def __post_init__(self):
        for d, rows in enumerate(self.edges):
            if len(rows) != math.prod(len(r[0]) + 1 for r in self.edges[:d]):
                raise ValueError(f"dimension {d} needs one row of edges per cell before it")
            if len({len(r) for r in rows}) != 1 or any(len(r) and not np.all(np.diff(r) > 0) for r in rows):
                raise ValueError(f"the edges of dimension {d} are ragged or not strictly increasing")

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(len(rows[0]) + 1 for rows in self.edges)

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        """Tokens (...) of observations (..., D), no masking."""
        obs = self._observations(obs)
        token = np.zeros(obs.shape[:-1], dtype=np.int64)
        for d, rows in enumerate(self.edges):
            e = np.asarray(rows, dtype=np.float64)[token]  # (..., n_d − 1): the edges of each value's cell
            token = token * (e.shape[-1] + 1) + (obs[..., d, None] >= e).sum(-1)  # = np.digitize
        return token

    @classmethod
    def quantile(cls, sample: np.ndarray, counts) -> "NestedBins":
        """Each dimension in turn cut at the k/n quantiles of the calibration sample (m, D)
        inside each cell of the dimensions before it: every cell holds ~1/n_bins of it."""
        sample = np.asarray(sample, dtype=np.float64)
        token = np.zeros(len(sample), dtype=np.int64)
        edges = []
        for d, n in enumerate(counts):
            rows = []
            for c in range(math.prod(counts[:d])):
                inside = sample[token == c, d]
                if len(inside) < n:
                    raise ValueError(f"the calibration sample has {len(inside)} values in a cell; "
                                     f"it cannot be cut in {n}")
                rows.append(tuple(float(x) for x in np.quantile(inside, np.arange(1, n) / n)))
            edges.append(tuple(rows))
            token = token * n + (sample[:, d, None] >= np.asarray(rows)[token]).sum(-1)
        return cls(tuple(edges))


@runtime_checkable
class Testbed(Protocol):
    """What a testbed provides. Implementations: `spring.SpringTestbed`, `ring.RingWalker`,
    `popgym_envs.PositionOnlyCartPole`, `popgym_envs.PositionOnlyPendulum`."""

    name: str
    """a short name for data files and logs"""
    state_names: tuple[str, ...]
    """the hidden state's columns (`Episodes.state[..., i]`)"""

    @property
    def n_tokens(self) -> int:
        """Vocabulary size, the mask token included (the spring: 16 bins + 1 = 17)."""

    @property
    def mask_token(self) -> int:
        """The token of an unobserved step, always `n_tokens − 1`."""

    @property
    def n_actions(self) -> int:
        """Size of the action alphabet."""

    @property
    def a0(self) -> int | None:
        """Index of the "do nothing" action, None if the environment has none."""

    def observed(self, t) -> np.ndarray:
        """Whether absolute step(s) t carry a token."""

    def sample(self, n: int, T: int, rng: np.random.Generator) -> Episodes:
        """n fresh episodes of T steps, every random draw taken from `rng` (same generator
        state, same arrays)."""

    def tokenise(self, obs: np.ndarray) -> np.ndarray:
        """Tokens (0 … n_tokens − 2) of raw observations, by the testbed's fixed rule, unmasked."""

    @property
    def alphabet(self):
        """The `uwm.alphabet.Alphabet` the models are built from: tokens, action values, padding."""

    def counterfactual(self, ep: Episodes, t: int, actions: np.ndarray,
                       rng: np.random.Generator) -> Episodes:
        """Sim(s_t, ã): steps ≤ t of `ep`, then k steps simulated from the true hidden state
        s_t under the (n, k) `actions` (`splice`): t+k+1 steps."""

    def posterior(self, tokens: np.ndarray, actions: np.ndarray) -> np.ndarray | None:
        """The exact (or a reference) belief over the hidden state at the last step given
        tokens (n, T) and actions (n, ≥ T−1), one array per sequence; None where the testbed
        has none."""


def problems(tb: Testbed, ep: Episodes, n: int | None = None, T: int | None = None) -> list[str]:
    """What is wrong with episodes `ep` as a sample of testbed `tb` (an empty list: nothing).
    Checks the shapes and dtypes, the token and action ranges, that the mask token is exactly
    where the schedule leaves a step unobserved, and that the hidden state is finite."""
    out = []
    n = ep.tokens.shape[0] if n is None else n
    T = ep.tokens.shape[1] if T is None else T
    d = len(tb.state_names)
    expected = (("tokens", ep.tokens, (n, T), "i"), ("actions", ep.actions, (n, T), "i"),
                ("state", ep.state, (n, T, d), "f"), ("observed", ep.observed, (n, T), "b"))
    for name, arr, shape, kind in expected:
        if arr.shape != shape:
            out.append(f"{name} has shape {arr.shape}, expected {shape}")
        if arr.dtype.kind != kind:
            out.append(f"{name} has dtype {arr.dtype}")
    if out:
        return out
    if ep.tokens.min() < 0 or ep.tokens.max() >= tb.n_tokens:
        out.append(f"tokens outside 0…{tb.n_tokens - 1}")
    if ep.actions.min() < 0 or ep.actions.max() >= tb.n_actions:
        out.append(f"actions outside 0…{tb.n_actions - 1}")
    if not np.array_equal(ep.observed, ep.tokens != tb.mask_token):
        out.append("the mask token is not exactly on the unobserved steps")
    if not np.array_equal(ep.observed, np.broadcast_to(tb.observed(np.arange(T)), (n, T))):
        out.append("the observed steps do not follow the testbed's schedule")
    if not np.isfinite(ep.state).all():
        out.append("the hidden state is not finite")
    return out


def validate(tb: Testbed, ep: Episodes, n: int | None = None, T: int | None = None) -> None:
    """Raise ValueError naming every problem of `problems`."""
    found = problems(tb, ep, n, T)
    if found:
        raise ValueError(f"{tb.name}: " + "; ".join(found))


def last_observed(observed: np.ndarray, t_now: int, k: int) -> np.ndarray:
    """(n, k) indices of the last k observed steps ≤ t_now of each episode, oldest first."""
    seen = observed[:, : t_now + 1]
    if (seen.sum(1) < k).any():
        raise ValueError(f"some context has fewer than {k} observed steps up to t = {t_now}")
    # the stable sort puts the observed steps (key 0) first, in time order: keep the last k
    order = np.argsort(~seen, axis=1, kind="stable")
    counts = seen.sum(1)
    pick = counts[:, None] - k + np.arange(k)[None, :]
    return np.take_along_axis(order, pick, 1)


def _heldout_accuracy(X: np.ndarray, y: np.ndarray) -> float:
    """Held-out accuracy of the package's classification readout (standardise, then logistic
    regression at `probes.LOGISTIC_C`), fitted on the first half and scored on the second, as
    `uwm.evaluate.label_diagnostics` does."""
    from sklearn.linear_model import LogisticRegression
    from sklearn.pipeline import make_pipeline
    from sklearn.preprocessing import StandardScaler

    from ..probes import LOGISTIC_C

    half = len(y) // 2
    if len(np.unique(y[:half])) < 2:  # one class to learn from: the readout is that class
        return float((y[half:] == y[0]).mean())
    clf = make_pipeline(StandardScaler(), LogisticRegression(C=LOGISTIC_C, max_iter=2000))
    return float(clf.fit(X[:half], y[:half]).score(X[half:], y[half:]))


def leakage(tb: Testbed, ep: Episodes, labels: np.ndarray, t_now: int = T_NOW,
            n_last: int = N_LAST) -> dict:
    """Balance and leakage of a binary label (protocol §8): the share of label 1, the held-out
    accuracy of the training half's majority class, and the held-out accuracy of a readout that
    sees only the last observed token of the context (one-hot), or the last `n_last` (one-hot
    each, concatenated). All four numbers are in [0, 1]."""
    labels = np.asarray(labels)
    if labels.shape != (ep.n,) or not np.isin(labels, (0, 1)).all():
        raise ValueError("labels must be one 0/1 value per episode")
    labels = labels.astype(np.int64)
    idx = last_observed(ep.observed, t_now, n_last)
    onehot = np.eye(tb.n_tokens)[np.take_along_axis(ep.tokens, idx, 1)]  # (n, k, n_tokens)
    half = ep.n // 2
    majority = int(labels[:half].mean() >= 0.5)
    return {
        "n": int(ep.n),
        "class_balance": float(labels.mean()),
        "majority_accuracy": float((labels[half:] == majority).mean()),
        "last_token_accuracy": _heldout_accuracy(onehot[:, -1], labels),
        "last_tokens_accuracy": _heldout_accuracy(onehot.reshape(ep.n, -1), labels),
        "n_last": int(n_last),
    }


# ------------------------------------------------------------------ protocol §13's choice rule

BALANCE = (0.4, 0.6)
"""The window a candidate indicator label's class balance (share of label 1) must lie in."""
LEAKAGE_TIE = 0.01
"""Two candidates whose last-tokens leakage differs by less than this are tied: the one named
first is kept (for CartPole's terminations, `continue`, which keeps the actions independent
of the state)."""


def least_leaking(candidates: dict[str, dict]) -> str:
    """Protocol §13's rule for a testbed's open choices, fixed before any run: among the
    candidates (name → `leakage` on the validation seeds' episodes, in the order the protocol
    names them) whose class balance lies in `BALANCE`, the one whose label the last observed
    tokens predict least well (`last_tokens_accuracy`); a tie within `LEAKAGE_TIE` goes to the
    one named first. Raises when no candidate is balanced (the protocol then needs an
    amendment, before any run)."""
    ok = {n: d for n, d in candidates.items() if BALANCE[0] <= d["class_balance"] <= BALANCE[1]}
    if not ok:
        raise ValueError(f"no candidate label has a class balance in {list(BALANCE)}: "
                         + ", ".join(f"{n} {d['class_balance']:.3f}" for n, d in candidates.items()))
    low = min(d["last_tokens_accuracy"] for d in ok.values())
    return next(n for n, d in ok.items() if d["last_tokens_accuracy"] < low + LEAKAGE_TIE)
