"""Vector-latent JEPAs (LSTM, GRU, orthogonal RNN, MLP) and the supervised recurrent control.

The LSTM-JEPA-CF reproduces the authors' record (protocol §3) to the parameter: observation
embedding 8, action embedding 2, a 1-layer LSTM with hidden 12 (encoder 1298 parameters with
both embeddings), projection 12→64→12 (1612), predictor MLP over (latent, action embedding)
with hidden 64 (1740), predictor head 12→64→12 (1612): 6262 in all. The branches are
asymmetric, BYOL-style: online = predictor → projection → predictor head; target = EMA
encoder → EMA projection (protocol §8 "asymmetric branches").

Besides the authors' MLP predictor, the predictors the paper names as natural baselines and
never trains (ours, notebook 08): a Lie-algebra (orthogonal) predictor, the vector analogue of
UWM-JEPA's unitary; a causal-attention (Transformer) predictor over the action tokens; a
diagonal state-space (LRU-style) predictor; and a neural-ODE predictor.
"""
from __future__ import annotations

import copy
import math
from dataclasses import dataclass

import torch
import torch.nn.functional as F
from torch import nn

from . import alphabet as alphabets
from .env import EnvConfig

PREDICTORS = ("mlp", "residual", "lie", "transformer", "ssm", "ode")


@dataclass(frozen=True)
class VectorConfig:
    """A vector JEPA. Defaults are the authors' LSTM-JEPA-CF record (protocol §3)."""

    encoder: str = "lstm"
    """lstm | gru | ortho | mlp"""
    predictor: str = "mlp"
    """mlp (plain: z' = f(z, a)) | residual (z' = z + f(z, a)) | lie (z' = exp(A0 + a·A1) z, A0, A1
    skew-symmetric) | transformer (causal attention over z_t and the action tokens) | ssm
    (diagonal complex state space, LRU-style) | ode (dz/dτ = f(z, a) over one step, RK4).
    The last four are ours (`LiePredictor` …): the paper names them as future baselines"""
    ode_steps: int = 2
    """fixed RK4 steps per prediction step of the ode predictor (choose)"""
    attn_key: int = 3
    """query/key width per head of the transformer predictor (choose: 3 keeps it within 15 % of
    UWM-JEPA's parameter count at latent 12, with or without LayerNorm in the heads)"""
    hidden: int = 12
    """latent / recurrent state size (fact: 12)"""
    obs_embed: int = 8
    """observation embedding width (fact)"""
    action_embed: int = 2
    """action embedding width (fact)"""
    mlp_hidden: int = 64
    """hidden width of projection, predictor and predictor head (fact)"""
    mlp_window: int = 15
    """steps an MLP encoder sees (the last `mlp_window`, left-padded with the mask token)"""
    mlp_encoder_hidden: int = 8
    """hidden width of the MLP encoder: 8 gives 1316 parameters, the LSTM encoder's 1298"""
    head_norm: str = "none"
    """none | layernorm: a LayerNorm after the first layer of the predictor, projection and
    predictor head (choose; a tuning axis of the vector protocol, +384 parameters, 6 %)"""
    head_act: str = "gelu"
    """gelu | relu: the nonlinearity of those MLPs (choose; a tuning axis)"""

    def __post_init__(self):
        if self.head_norm not in ("none", "layernorm"):
            raise ValueError(f"unknown head_norm {self.head_norm!r}; choose none or layernorm")
        if self.head_act not in ("gelu", "relu"):
            raise ValueError(f"unknown head_act {self.head_act!r}; choose gelu or relu")
        if self.predictor not in PREDICTORS:
            raise ValueError(f"unknown predictor {self.predictor!r}; choose one of {', '.join(PREDICTORS)}")
        if self.predictor == "ssm" and self.hidden % 2:
            raise ValueError(f"the ssm predictor pairs latent coordinates into complex modes; "
                             f"hidden must be even, got {self.hidden}")
        if self.ode_steps < 1 or self.attn_key < 1:
            raise ValueError("ode_steps and attn_key must be at least 1")


def _mlp(d_in: int, d_hidden: int, d_out: int, norm: str = "none", act: str = "gelu") -> nn.Sequential:
    """Linear → [LayerNorm] → GELU/ReLU → Linear."""
    mid = [nn.LayerNorm(d_hidden)] if norm == "layernorm" else []
    return nn.Sequential(nn.Linear(d_in, d_hidden), *mid, nn.GELU() if act == "gelu" else nn.ReLU(),
                         nn.Linear(d_hidden, d_out))


class OrthoRNN(nn.Module):
    """h ← tanh(W_x x + W_h h + b) with W_h kept orthogonal (orthogonal parametrisation)."""

    def __init__(self, d_in: int, hidden: int):
        super().__init__()
        self.inp = nn.Linear(d_in, hidden)
        self.rec = nn.utils.parametrizations.orthogonal(nn.Linear(hidden, hidden, bias=False))

    def forward(self, x):  # (B, T, d_in) -> (out, h)
        h = x.new_zeros(x.shape[0], self.rec.weight.shape[0])
        W = self.rec.weight  # computed once per call, not per step
        xs = self.inp(x)
        for j in range(x.shape[1]):
            h = torch.tanh(xs[:, j] + h @ W.T)
        return None, h


class LiePredictor(nn.Module):
    """z' = exp(A0 + a·A1) z with A0, A1 skew-symmetric, a the action's value (−2…2): every step
    is a rotation, so the rollout preserves ‖z‖, the vector analogue of UWM-JEPA's
    U(a) = exp(−i(H0 + a·H1)Δt). Each generator is stored as its d(d−1)/2 free entries."""

    def __init__(self, d: int, init_scale: float = 0.1,
                 values: tuple[float, ...] = alphabets.Alphabet.spring().actions):
        super().__init__()
        n = d * (d - 1) // 2
        self.d = d
        self.A0 = nn.Parameter(init_scale * torch.randn(n) / math.sqrt(d))
        self.A1 = nn.Parameter(init_scale * torch.randn(n) / math.sqrt(d))
        self.register_buffer("rows", torch.triu_indices(d, d, 1), persistent=False)
        self.register_buffer("a", torch.tensor(values, dtype=torch.float32), persistent=False)

    def skew(self, w):
        S = w.new_zeros(self.d, self.d)
        S[self.rows[0], self.rows[1]] = w
        return S - S.T

    def operators(self, h1_scale: float = 1.0) -> torch.Tensor:
        """The five rotations exp(A0 + a·A1), (5, d, d), one batched matrix_exp."""
        A0, A1 = self.skew(self.A0), self.skew(self.A1)
        return torch.matrix_exp(A0 + (h1_scale * self.a)[:, None, None] * A1)

    def ratio(self) -> float:
        """‖A1‖/‖A0‖ (Frobenius), the analogue of UWM-JEPA's ‖H1‖/‖H0‖."""
        return float(self.A1.detach().norm() / self.A0.detach().norm())


class DiagonalSSM(nn.Module):
    """A diagonal state-space step, LRU-style: the latent holds d/2 complex modes c, and
    c' = λ ⊙ c + B e(a), λ = exp(−exp(ν) + iθ) so that |λ| < 1 always. Initialised as the LRU:
    |λ| uniform in [0.9, 0.999], phase uniform in [0, π]."""

    def __init__(self, d: int, d_action: int):
        super().__init__()
        n = d // 2
        r = 0.9 + 0.099 * torch.rand(n)
        self.nu = nn.Parameter(torch.log(-torch.log(r)))
        self.theta = nn.Parameter(math.pi * torch.rand(n))
        self.B = nn.Linear(d_action, d)
        self.n = n

    def forward(self, z, e):
        mod = torch.exp(-torch.exp(self.nu))
        cos, sin = mod * torch.cos(self.theta), mod * torch.sin(self.theta)
        re, im = z[..., : self.n], z[..., self.n :]
        return torch.cat([cos * re - sin * im, sin * re + cos * im], -1) + self.B(e)


class ODEPredictor(nn.Module):
    """z' = z(1) for dz/dτ = f(z, e(a)), z(0) = z, f an MLP; integrated by torchdiffeq's fixed-step
    RK4, so every step costs the same and the result is deterministic."""

    def __init__(self, d: int, d_action: int, hidden: int, steps: int, norm: str, act: str):
        super().__init__()
        self.f = _mlp(d + d_action, hidden, d, norm, act)
        self.step_size = 1.0 / steps
        self.register_buffer("t", torch.tensor([0.0, 1.0]), persistent=False)

    def forward(self, z, e):
        from torchdiffeq import odeint

        return odeint(lambda _, y: self.f(torch.cat([y, e], -1)), z, self.t, method="rk4",
                      options={"step_size": self.step_size})[-1]


def sinusoidal_positions(n: int, d: int) -> torch.Tensor:
    """The Transformer's fixed positional code, (n, d): no parameters, defined at any length."""
    pos = torch.arange(n, dtype=torch.float32)[:, None]
    freq = torch.exp(-math.log(10000.0) * torch.arange(0, d, 2, dtype=torch.float32) / d)
    pe = torch.zeros(n, d)
    pe[:, 0::2], pe[:, 1::2] = torch.sin(pos * freq), torch.cos(pos * freq)[:, : d // 2]
    return pe


class TransformerPredictor(nn.Module):
    """Causal self-attention over the tokens [z_t, e(a_t), …, e(a_{t+k−1})] with fixed sinusoidal
    positions; the output at action token j is ẑ_{t+j}. One pre-LayerNorm attention block with
    narrow queries and keys and no feed-forward layer, which keeps the model within 15 % of
    UWM-JEPA's parameter count. Not recurrent: the k predictions come from one pass."""

    def __init__(self, d: int, d_action: int, heads: int = 2, d_key: int = 3):
        super().__init__()
        self.heads, self.d_key = heads, d_key
        self.action_in = nn.Linear(d_action, d)
        self.norm = nn.LayerNorm(d)
        self.q = nn.Linear(d, heads * d_key, bias=False)
        self.k = nn.Linear(d, heads * d_key, bias=False)
        self.v = nn.Linear(d, d, bias=False)

    def forward(self, z, e):  # z (B, d), e (B, K, d_action) -> (B, K, d)
        x = torch.cat([z[:, None], self.action_in(e)], 1)
        B, n, d = x.shape
        x = x + sinusoidal_positions(n, d).to(x)
        h = self.norm(x)
        q = self.q(h).view(B, n, self.heads, self.d_key).transpose(1, 2)
        k = self.k(h).view(B, n, self.heads, self.d_key).transpose(1, 2)
        v = self.v(h).view(B, n, self.heads, d // self.heads).transpose(1, 2)
        att = F.scaled_dot_product_attention(q, k, v, is_causal=True)
        return (x + att.transpose(1, 2).reshape(B, n, d))[:, 1:]


class VectorEncoder(nn.Module):
    """Tokens (B, T) and actions (B, T−1) → z (B, hidden). Step j reads emb(o_j) and the action
    a_{j−1} that led into it (the zero action at j = 0)."""

    def __init__(self, cfg: VectorConfig, env: EnvConfig | alphabets.Alphabet):
        super().__init__()
        ab = alphabets.of(env)
        self.cfg, self.mask_token, self.a_pad = cfg, ab.mask_token, ab.a_pad
        self.obs = nn.Embedding(ab.vocab_size, cfg.obs_embed)
        self.act = nn.Embedding(ab.n_actions, cfg.action_embed)
        d_in = cfg.obs_embed + cfg.action_embed
        if cfg.encoder == "lstm":
            self.core = nn.LSTM(d_in, cfg.hidden, batch_first=True)
        elif cfg.encoder == "gru":
            self.core = nn.GRU(d_in, cfg.hidden, batch_first=True)
        elif cfg.encoder == "ortho":
            self.core = OrthoRNN(d_in, cfg.hidden)
        elif cfg.encoder == "mlp":
            self.core = _mlp(cfg.mlp_window * d_in, cfg.mlp_encoder_hidden, cfg.hidden)
        else:
            raise ValueError(f"unknown encoder {cfg.encoder!r}")

    def inputs(self, tokens, actions):
        prev = torch.cat([torch.full_like(actions[:, :1], self.a_pad), actions[:, : tokens.shape[1] - 1]], 1)
        return torch.cat([self.obs(tokens), self.act(prev)], -1)  # (B, T, d_in)

    def forward(self, tokens, actions):
        if self.cfg.encoder == "mlp":
            W, T = self.cfg.mlp_window, tokens.shape[1]
            if T < W:  # left-pad: an empty past is all masked
                pad = torch.full_like(tokens[:, :1], self.mask_token).expand(-1, W - T)
                tokens = torch.cat([pad, tokens], 1)
                actions = torch.cat([torch.full_like(pad, self.a_pad), actions], 1)
            x = self.inputs(tokens[:, -W:], actions[:, -(W - 1):] if W > 1 else actions[:, :0])
            return self.core(x.flatten(1))
        out = self.core(self.inputs(tokens, actions))[1]
        h = out[0] if isinstance(out, tuple) else out  # LSTM returns (h, c)
        return h[-1] if h.dim() == 3 else h


class VectorJEPA(nn.Module):
    """A vector-latent JEPA with the same interface as `uwm.model.UWMJEPA`."""

    kind = "vector"

    def __init__(self, cfg: VectorConfig = VectorConfig(), env: EnvConfig | alphabets.Alphabet = EnvConfig()):
        super().__init__()
        self.cfg = cfg
        h = cfg.hidden
        self.encoder = VectorEncoder(cfg, env)
        style = {"norm": cfg.head_norm, "act": cfg.head_act}
        a = cfg.action_embed
        self.predictor = {
            "lie": lambda: LiePredictor(h, values=alphabets.of(env).actions),
            "ssm": lambda: DiagonalSSM(h, a),
            "ode": lambda: ODEPredictor(h, a, cfg.mlp_hidden, cfg.ode_steps, **style),
            "transformer": lambda: TransformerPredictor(h, a, d_key=cfg.attn_key),
        }.get(cfg.predictor, lambda: _mlp(h + a, cfg.mlp_hidden, h, **style))()
        self.projection = _mlp(h, cfg.mlp_hidden, h, **style)
        self.predictor_head = _mlp(h, cfg.mlp_hidden, h, **style)
        self.target_encoder = copy.deepcopy(self.encoder).requires_grad_(False)
        self.target_projection = copy.deepcopy(self.projection).requires_grad_(False)
        self.latent_dim = h

    def step_operators(self):
        return None  # the Lie predictor's rotations depend on h1_scale: made per rollout

    def encode(self, tokens, actions, target: bool = False, ops=None):
        return (self.target_encoder if target else self.encoder)(tokens, actions)

    def _step(self, z, a, rotations=None):
        kind = self.cfg.predictor
        if kind == "lie":
            return (rotations[a] @ z[..., None])[..., 0]
        e = self.encoder.act(a)
        if kind in ("ssm", "ode"):
            return self.predictor(z, e)
        dz = self.predictor(torch.cat([z, e], -1))
        return z + dz if kind == "residual" else dz

    def predict_steps(self, z, actions, h1_scale: float = 1.0):
        """ẑ_{t+1} … ẑ_{t+k}: the step iterated, or one attention pass (transformer). h1_scale
        scales the Lie predictor's action generator A1 (the analogue of UWM-JEPA's H1 = 0
        control); the other predictors have no such term and ignore it."""
        if self.cfg.predictor == "transformer":
            return list(self.predictor(z, self.encoder.act(actions)).unbind(1))
        rotations = self.predictor.operators(h1_scale) if self.cfg.predictor == "lie" else None
        out = []
        for j in range(actions.shape[1]):
            z = self._step(z, actions[:, j], rotations)
            out.append(z)
        return out

    def predict(self, z, actions, h1_scale: float = 1.0, ops=None):
        return self.predict_steps(z, actions, h1_scale)[-1] if actions.shape[1] else z

    def latent(self, z):
        return z

    def project_online(self, z):
        return self.predictor_head(self.projection(z))

    def project_target(self, z):
        with torch.no_grad():
            return self.target_projection(z)

    def target_modules(self):
        return [(self.encoder, self.target_encoder), (self.projection, self.target_projection)]

    def action_ratio(self) -> float:
        """‖A1‖/‖A0‖ for the Lie predictor; undefined (NaN) for the others."""
        return self.predictor.ratio() if self.cfg.predictor == "lie" else float("nan")


class SupervisedControl(nn.Module):
    """The directly supervised recurrent control (protocol §3): an LSTM reads the context, then the
    K future steps as masked tokens with their actions, and a linear head gives the logit of
    1[v_{t+K} > 0]. Not a JEPA: trained on the label itself."""

    kind = "supervised"

    def __init__(self, hidden: int = 12, env: EnvConfig | alphabets.Alphabet = EnvConfig()):
        super().__init__()
        self.encoder = VectorEncoder(VectorConfig(hidden=hidden), env)
        self.out = nn.Linear(hidden, 1)

    def forward(self, tokens, actions):
        return self.out(self.encoder(tokens, actions))[:, 0]


def parameter_counts(model: nn.Module) -> dict[str, int]:
    """Trainable parameters per top-level part, and the total (the EMA copies excluded). A
    parameter shared by two parts (UWM-JEPA's filter tying) counts once, in the first."""
    seen, counts = set(), {}
    for name, m in model.named_children():
        own = [p for p in m.parameters() if p.requires_grad and id(p) not in seen]
        seen |= {id(p) for p in own}
        counts[name] = sum(p.numel() for p in own)
    counts = {k: v for k, v in counts.items() if v}
    counts["total"] = sum(counts.values())
    return counts
