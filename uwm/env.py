"""The partially observed spring (protocol §1).

Hidden state s = (x, v); only a binned position token is ever observed, and only on every
third step. Everything here is batched numpy driven by a seeded ``numpy.random.Generator``,
so the same seed gives the same trajectories on any machine.

Time convention (used everywhere in the package): ``s_t`` is the state at step t, the token
``o_t`` is emitted from ``x_t``, and the action ``a_t`` moves ``s_t`` to ``s_{t+1}``. The
context is steps ``0 … T_c-1``; "now" is ``t = T_c - 1``. A horizon-k target observes
``o_{≤t+k}``; the predictor is fed ``a_t … a_{t+k-1}``.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

ACTIONS = np.array([-2, -1, 0, 1, 2])
"""The discrete action alphabet (fact, protocol §1); models see the index 0…4."""
N_ACTIONS = len(ACTIONS)
A0 = 2
"""Index of the zero action (the passive mode and the 'no-action' control)."""


@dataclass(frozen=True)
class EnvConfig:
    """The spring. Fields marked 'fact' come from the paper, the rest are our choice (protocol §1)."""

    n_bins: int = 16
    """position bins (fact: vocab 17 = 16 bins + 1 mask token)"""
    stride: int = 3
    """a token every `stride` steps (fact)"""
    obs_phase: int = 0
    """observation phase (choose; a protocol axis): step t carries a token when
    t ≡ obs_phase (mod stride). The paper says only "stride 3". 0: tokens at 0, 3, …, 12, so
    the last context step t = 14 is masked and t+1 is observed; 2: tokens at 2, 5, …, 14, so
    the context ends on an observation and t+1, t+2 are masked. 0 is the default because it
    is the plain reading of a stride counted from the context start (step 0 observed), and
    no validation criterion chose otherwise (notebook 07 maps both)"""
    context_len: int = 15
    """context steps 0…14 (fact)"""
    horizon: int = 5
    """trained prediction horizon K (fact)"""
    action_strength: float = 1.5
    """force per action unit entering the dynamics (fact)"""
    omega: float = 2.0
    """spring angular frequency (choose). With ω = 1 the sign of v_{t+5} is ≈ −sign(x_12), so the
    last observed token alone decodes the label; at ω = 2 the seven steps from the last token to
    t+5 turn the phase by 3.5 rad, and the label needs the whole context (notebook 05 reports
    the last token's and a supervised linear model's accuracy)"""
    dt: float = 0.25
    """integration step (choose)"""
    damping: float = 0.0
    """linear velocity damping per unit time (choose)"""
    force_scale: float = 2 / 3
    """force = force_scale · action_strength · a, i.e. β = 1.0 per action unit as in protocol §8's
    prototype: wrong and negated actions flip a share of the indicator labels large enough to
    test, and x stays in the binned range almost always (choose; notebook 05 reports the
    oracle flip shares)"""
    process_noise: float = 0.02
    """std of Gaussian noise added to v each step (choose)"""
    init_range: float = 1.5
    """x_0, v_0 ~ U[-init_range, init_range] (choose)"""
    bin_range: float = 2.0
    """bins cover [-bin_range, bin_range]; positions outside are clipped to the edge bins (choose)"""

    def __post_init__(self):
        if not 0 <= self.obs_phase < self.stride:
            raise ValueError(f"obs_phase must be in 0…{self.stride - 1}, got {self.obs_phase}")

    def observed(self, t):
        """Whether absolute step(s) t carry a token (an int or an array of steps)."""
        return (np.asarray(t) - self.obs_phase) % self.stride == 0

    @property
    def vocab_size(self) -> int:
        return self.n_bins + 1

    @property
    def mask_token(self) -> int:
        return self.n_bins

    @property
    def t_now(self) -> int:
        return self.context_len - 1


@dataclass
class Batch:
    """A batch of trajectories. Shapes: B examples, L steps."""

    tokens: np.ndarray
    """(B, L) int64 observation tokens, `mask_token` where unobserved"""
    actions: np.ndarray
    """(B, L) int64 action indices 0…4; a_t moves s_t to s_{t+1}"""
    x: np.ndarray
    """(B, L) hidden position"""
    v: np.ndarray
    """(B, L) hidden velocity"""
    meta: dict = field(default_factory=dict)


def step(cfg: EnvConfig, x, v, a_idx, rng: np.random.Generator | None):
    """One semi-implicit Euler step of the spring under action indices `a_idx`."""
    force = cfg.force_scale * cfg.action_strength * ACTIONS[a_idx]
    v = v + cfg.dt * (-(cfg.omega**2) * x - cfg.damping * v + force)
    if rng is not None and cfg.process_noise > 0:
        v = v + cfg.process_noise * rng.standard_normal(np.shape(v))
    x = x + cfg.dt * v
    return x, v


def tokenize(cfg: EnvConfig, x: np.ndarray, t0: int = 0) -> np.ndarray:
    """Bin positions and mask every step whose absolute index t0+j is unobserved
    (`EnvConfig.observed`)."""
    edges = np.linspace(-cfg.bin_range, cfg.bin_range, cfg.n_bins + 1)[1:-1]
    tok = np.digitize(x, edges).astype(np.int64)
    t = t0 + np.arange(x.shape[-1])
    return np.where(cfg.observed(t), tok, cfg.mask_token)


def rollout(cfg: EnvConfig, x0, v0, actions: np.ndarray, rng, t0: int = 0):
    """Advance states (B,) under (B, n) action indices; returns x, v of shape (B, n+1)
    starting with the given state, and the tokens of those states (absolute index from t0)."""
    B, n = actions.shape
    xs = np.empty((B, n + 1))
    vs = np.empty((B, n + 1))
    xs[:, 0], vs[:, 0] = x0, v0
    for j in range(n):
        xs[:, j + 1], vs[:, j + 1] = step(cfg, xs[:, j], vs[:, j], actions[:, j], rng)
    return xs, vs, tokenize(cfg, xs, t0)


def sample_actions(rng: np.random.Generator, shape, passive: bool = False) -> np.ndarray:
    """Uniform action indices, or the zero action everywhere in the passive mode."""
    if passive:
        return np.full(shape, A0, dtype=np.int64)
    return rng.integers(0, N_ACTIONS, size=shape, dtype=np.int64)


def trajectories(cfg: EnvConfig, batch: int, length: int, rng: np.random.Generator,
                 passive: bool = False) -> Batch:
    """`batch` fresh trajectories of `length` steps (actuated, or passive with a = 0)."""
    x0 = rng.uniform(-cfg.init_range, cfg.init_range, batch)
    v0 = rng.uniform(-cfg.init_range, cfg.init_range, batch)
    actions = sample_actions(rng, (batch, length), passive)
    xs, vs, _ = rollout(cfg, x0, v0, actions[:, : length - 1], rng)
    return Batch(tokens=tokenize(cfg, xs), actions=actions, x=xs, v=vs)


def counterfactual(cfg: EnvConfig, b: Batch, t: int, cf_actions: np.ndarray,
                   rng: np.random.Generator | None) -> Batch:
    """Sim(s_t, ã): keep steps ≤ t of `b`, then advance the true hidden state s_t under the
    (B, k) counterfactual actions and emit the tokens of that alternative future.

    The returned batch has length t+k+1; its actions a_t…a_{t+k-1} are ã."""
    k = cf_actions.shape[1]
    xs, vs, toks = rollout(cfg, b.x[:, t], b.v[:, t], cf_actions, rng, t0=t)
    actions = np.concatenate([b.actions[:, :t], cf_actions, np.full((len(cf_actions), 1), A0)], 1)
    return Batch(
        tokens=np.concatenate([b.tokens[:, : t + 1], toks[:, 1:]], 1),
        actions=actions.astype(np.int64),
        x=np.concatenate([b.x[:, : t + 1], xs[:, 1:]], 1),
        v=np.concatenate([b.v[:, : t + 1], vs[:, 1:]], 1),
    )


@dataclass
class IndicatorSet:
    """The hidden-velocity indicator task (protocol §4 row 05): y = 1[v_{t+K} > 0].

    The token at t+K is masked by the stride (t+K = 19 is unobserved at either phase), so the
    label cannot be read off an observed frame."""

    context: Batch
    """full trajectories of length t+K+1 under the true actions"""
    labels: np.ndarray
    """(B,) int64, 1[v_{t+K} > 0] under the true actions"""
    last_token: np.ndarray
    """(B,) the last observed token of the context (for the leakage diagnostic)"""


def indicator_set(cfg: EnvConfig, n: int, rng: np.random.Generator) -> IndicatorSet:
    t, K = cfg.t_now, cfg.horizon
    b = trajectories(cfg, n, t + K + 1, rng)
    assert not cfg.observed(t + K), "the indicator's target step must be unobserved"
    last_obs = max(j for j in range(t + 1) if cfg.observed(j))
    return IndicatorSet(context=b, labels=(b.v[:, t + K] > 0).astype(np.int64),
                        last_token=b.tokens[:, last_obs])


def oracle_labels(cfg: EnvConfig, b: Batch, actions: np.ndarray) -> np.ndarray:
    """The indicator label the simulator gives from the true s_t under other (B, K) actions,
    noise-free: the oracle behind the 'does the task need the actions?' diagnostic."""
    t = cfg.t_now
    _, vs, _ = rollout(cfg, b.x[:, t], b.v[:, t], actions, None, t0=t)
    return (vs[:, -1] > 0).astype(np.int64)


def perturbed_actions(kind: str, actions: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Test-time action conditions on (B, k) action indices.

    correct, none (a = 0), reversed (time-reversed), negated (a → −a), wrong (fresh uniform
    draw), shuffled_batch (another example's sequence: a derangement across the batch),
    shuffled_time (each sequence's own actions permuted in time: keeps the total impulse)."""
    if kind == "correct":
        return actions.copy()
    if kind == "none":
        return np.full_like(actions, A0)
    if kind == "reversed":
        return actions[:, ::-1].copy()
    if kind == "negated":
        return (N_ACTIONS - 1) - actions
    if kind == "wrong":
        return sample_actions(rng, actions.shape)
    if kind == "shuffled_batch":
        n = len(actions)
        perm = (np.arange(n) + rng.integers(1, n)) % n  # a random cyclic shift: no fixed point
        return actions[perm].copy()
    if kind == "shuffled_time":
        idx = np.argsort(rng.random(actions.shape), axis=1)
        return np.take_along_axis(actions, idx, 1)
    raise ValueError(f"unknown action condition {kind!r}")


CONDITIONS = ("correct", "none", "reversed", "negated", "wrong", "shuffled_batch", "shuffled_time")
