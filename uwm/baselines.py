"""Vector-latent JEPAs (LSTM, GRU, orthogonal RNN, MLP) and the supervised recurrent control.

The LSTM-JEPA-CF reproduces the authors' record (protocol §3) to the parameter: observation
embedding 8, action embedding 2, a 1-layer LSTM with hidden 12 (encoder 1298 parameters with
both embeddings), projection 12→64→12 (1612), predictor MLP over (latent, action embedding)
with hidden 64 (1740), predictor head 12→64→12 (1612): 6262 in all. The branches are
asymmetric, BYOL-style: online = predictor → projection → predictor head; target = EMA
encoder → EMA projection (protocol §8 "asymmetric branches").
"""
from __future__ import annotations

import copy
from dataclasses import dataclass

import torch
from torch import nn

from .env import A0, N_ACTIONS, EnvConfig


@dataclass(frozen=True)
class VectorConfig:
    """A vector JEPA. Defaults are the authors' LSTM-JEPA-CF record (protocol §3)."""

    encoder: str = "lstm"
    """lstm | gru | ortho | mlp"""
    predictor: str = "mlp"
    """mlp (plain: z' = f(z, a)) | residual (z' = z + f(z, a))"""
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


class VectorEncoder(nn.Module):
    """Tokens (B, T) and actions (B, T−1) → z (B, hidden). Step j reads emb(o_j) and the action
    a_{j−1} that led into it (the zero action at j = 0)."""

    def __init__(self, cfg: VectorConfig, env: EnvConfig):
        super().__init__()
        self.cfg, self.mask_token = cfg, env.mask_token
        self.obs = nn.Embedding(env.vocab_size, cfg.obs_embed)
        self.act = nn.Embedding(N_ACTIONS, cfg.action_embed)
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
        prev = torch.cat([torch.full_like(actions[:, :1], A0), actions[:, : tokens.shape[1] - 1]], 1)
        return torch.cat([self.obs(tokens), self.act(prev)], -1)  # (B, T, d_in)

    def forward(self, tokens, actions):
        if self.cfg.encoder == "mlp":
            W, T = self.cfg.mlp_window, tokens.shape[1]
            if T < W:  # left-pad: an empty past is all masked
                pad = torch.full_like(tokens[:, :1], self.mask_token).expand(-1, W - T)
                tokens = torch.cat([pad, tokens], 1)
                actions = torch.cat([torch.full_like(pad, A0), actions], 1)
            x = self.inputs(tokens[:, -W:], actions[:, -(W - 1):] if W > 1 else actions[:, :0])
            return self.core(x.flatten(1))
        out = self.core(self.inputs(tokens, actions))[1]
        h = out[0] if isinstance(out, tuple) else out  # LSTM returns (h, c)
        return h[-1] if h.dim() == 3 else h


class VectorJEPA(nn.Module):
    """A vector-latent JEPA with the same interface as `uwm.model.UWMJEPA`."""

    kind = "vector"

    def __init__(self, cfg: VectorConfig = VectorConfig(), env: EnvConfig = EnvConfig()):
        super().__init__()
        self.cfg = cfg
        h = cfg.hidden
        self.encoder = VectorEncoder(cfg, env)
        style = {"norm": cfg.head_norm, "act": cfg.head_act}
        self.predictor = _mlp(h + cfg.action_embed, cfg.mlp_hidden, h, **style)
        self.projection = _mlp(h, cfg.mlp_hidden, h, **style)
        self.predictor_head = _mlp(h, cfg.mlp_hidden, h, **style)
        self.target_encoder = copy.deepcopy(self.encoder).requires_grad_(False)
        self.target_projection = copy.deepcopy(self.projection).requires_grad_(False)
        self.latent_dim = h

    def step_operators(self):
        return None  # nothing to precompute per step

    def encode(self, tokens, actions, target: bool = False, ops=None):
        return (self.target_encoder if target else self.encoder)(tokens, actions)

    def _step(self, z, a):
        dz = self.predictor(torch.cat([z, self.encoder.act(a)], -1))
        return z + dz if self.cfg.predictor == "residual" else dz

    def predict(self, z, actions, h1_scale: float = 1.0, ops=None):
        for j in range(actions.shape[1]):
            z = self._step(z, actions[:, j])
        return z

    def predict_steps(self, z, actions, h1_scale: float = 1.0):
        out = []
        for j in range(actions.shape[1]):
            z = self._step(z, actions[:, j])
            out.append(z)
        return out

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
        return float("nan")


class SupervisedControl(nn.Module):
    """The directly supervised recurrent control (protocol §3): an LSTM reads the context, then the
    K future steps as masked tokens with their actions, and a linear head gives the logit of
    1[v_{t+K} > 0]. Not a JEPA: trained on the label itself."""

    kind = "supervised"

    def __init__(self, hidden: int = 12, env: EnvConfig = EnvConfig()):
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
