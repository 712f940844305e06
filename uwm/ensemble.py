"""Ensemble training: S runs of one model kind trained together, as one vectorised run.

At the paper's batch of 8 a training step is mostly dispatch overhead, so S runs whose configs
have the same model, shapes, target and regulariser form are stacked along a leading *run
axis* and stepped together. Members may differ in their seed and in every setting that acts
elementwise in the update or only on their own data (`MEMBER_SETTINGS`, `SIMULATOR_SETTINGS`):

- every parameter is one tensor of shape (S, …), initialised member by member exactly as a
  lone run initialises it (same torch seed, same `train.build_model`);
- every member draws its own batches from its own generator (`train.batches`), so member i
  sees exactly the stream it would see alone;
- the loss is the sum of the members' losses, each with its own regulariser weight. Member
  i's parameters enter only member i's loss, so the gradient of the sum is each member's own
  gradient; Adam, weight decay and the EMA are elementwise, so one update (`MemberAdam`, with
  each member's learning rate, warm-up and weight decay; the EMA with each member's τ
  schedule) serves every member and nothing couples them (clipping uses each member's own
  norm and threshold; every batch statistic of a regulariser is taken over a member's own
  batch, dim −2);
- a member whose loss turns NaN/inf is reported and dropped; the others go on.

The forward passes below mirror `UWMJEPA` and `VectorJEPA` operation by operation with the run
axis in front; `tests/test_ensemble.py` checks a member against the same config trained alone
by `train.train`, and that a member does not depend on who else is in its ensemble. After
training each member is unstacked into an ordinary model and gets the ordinary record.
"""
from __future__ import annotations

import logging
import time
from dataclasses import fields, replace

import numpy as np
import torch
import torch.nn.functional as F

from . import density as dm
from . import provenance
from . import train as T
from .env import EnvConfig
from .model import chain, filter_state, measurement_generators

log = logging.getLogger(__name__)

MODELS = ("uwm", "lstm", "gru", "ortho", "mlp", "supervised")
"""Model kinds the engine stacks (every one); UWM-JEPA variants with a learned head g_φ or
another dtype train alone through `train.train`."""

PREDICTORS = ("mlp", "residual", "lie", "ssm", "ode", "transformer")
"""The vector JEPAs' predictors the engine stacks (`VectorStack.predict`): all of them."""


VECTOR_MAX_WORK = 8 * 128
"""Largest batch × hidden for which the stacked recurrent cell (one batched matmul per step for
every member's gates) beats `nn.LSTM` run alone (measured on this machine, one thread, a whole
training step, interleaved repeats: LSTM-JEPA at hidden 63, batch 8 (504), ten stacked members
cost 0.40× a lone run each; the supervised control at hidden 12, batch 64 (768), 0.65×; but
LSTM-JEPA at hidden 255 (2040) 1.2× at four members, the supervised control at hidden 63 (4032)
1.4×)."""

LSTM_MAX_FUSED_WORK = 64 * 63
"""Largest batch × hidden for which an LSTM member is still cheaper in an ensemble when its
recurrence runs through torch's fused LSTM kernel, member by member (`lstm`), with the heads
and the update stacked: LSTM-JEPA at hidden 255, batch 8, 0.69× a lone run at ten members; the
supervised control at hidden 63, batch 64, 0.85×; at hidden 255, batch 64 (16320) 1.3×: that
one trains alone."""


def compatible(cfg: T.TrainConfig) -> bool:
    """Whether `cfg` can be trained as an ensemble member (and is cheaper that way)."""
    if cfg.model not in MODELS:
        return False
    if cfg.model == "uwm":
        u = cfg.uwm
        return u.head == "none" and u.encoder_actions and u.dtype == "complex64"
    lstm_core = cfg.model in ("lstm", "supervised")
    if cfg.batch * cfg.vector.hidden > (LSTM_MAX_FUSED_WORK if lstm_core else VECTOR_MAX_WORK):
        return False
    return cfg.model == "supervised" or cfg.vector.predictor in PREDICTORS


MEMBER_SETTINGS = ("seed", "lr", "weight_decay", "tau", "tau_schedule", "warmup", "reg_weight",
                   "grad_clip")
"""`TrainConfig` fields in which the members of one ensemble may differ: the seed (its own
initialisation and data stream) and the settings of the update, each applied per member
(learning rate and warm-up, weight decay, the EMA's τ and schedule, the regulariser's weight,
the clipping threshold). Whether an EMA target exists at all (τ > 0) is structure and must be
equal."""

SIMULATOR_SETTINGS = tuple(f.name for f in fields(EnvConfig)
                           if f.name not in ("n_bins", "context_len", "horizon"))
"""`EnvConfig` fields only the simulator reads (the observation phase and stride, the spring's
physics and noise): each member draws its own batches from its own config, so they may differ.
The token alphabet (n_bins) and the windows (context length, horizon) set the shapes and
must be equal."""


def group_key(cfg: T.TrainConfig):
    """Configs with equal keys can share an ensemble: equal in everything but `MEMBER_SETTINGS`
    and `SIMULATOR_SETTINGS` (None: the config trains alone)."""
    if not compatible(cfg):
        return None
    env = replace(cfg.env, **{f: getattr(EnvConfig, f) for f in SIMULATOR_SETTINGS})
    return replace(cfg, seed=0, lr=1.0, weight_decay=0.0, tau=float(cfg.ema_tau > 0),
                   tau_schedule="constant", warmup=0, reg_weight=0.0, grad_clip=0.0, env=env)


class MemberAdam:
    """`train.optimiser`'s Adam (torch's fused kernel, coupled L2 weight decay) over stacked
    tensors, where row i of every tensor is member i's and takes member i's learning rate and
    weight decay: the kernel is called once per distinct (lr, weight decay) on the rows of the
    members that have it. The kernel is elementwise, so a member's update is, bit for bit, the
    update its lone run makes, whoever else is in the ensemble."""

    betas, eps = (0.9, 0.999), 1e-8

    def __init__(self, params: list, state: list | None = None, step: int = 0):
        self.params = list(params)
        self.state = state or [(torch.zeros_like(p), torch.zeros_like(p)) for p in self.params]
        # Adam's step t (float32, where the lone run's fused Adam keeps it), shared: members step together
        self.count = torch.tensor(float(step), device=self.params[0].device)
        self.rows = [[t.unbind(0) for t in (p, m, v)] for p, (m, v) in zip(self.params, self.state)]

    def zero_grad(self, set_to_none: bool = True) -> None:
        for p in self.params:
            p.grad = None

    @torch.no_grad()
    def step(self, lr: list[float], weight_decay: list[float]) -> None:
        """One update; `lr` and `weight_decay` hold one value per member (row)."""
        self.count += 1
        live = [(rows, p.grad.unbind(0)) for rows, p in zip(self.rows, self.params) if p.grad is not None]
        groups: dict = {}
        for i, setting in enumerate(zip(lr, weight_decay)):
            groups.setdefault(setting, []).append(i)
        for (rate, decay), members in groups.items():
            ps, gs, ms, vs = [], [], [], []
            for (p, m, v), g in live:
                for i in members:
                    ps.append(p[i]), gs.append(g[i]), ms.append(m[i]), vs.append(v[i])
            torch._fused_adam_(ps, gs, ms, vs, [], [self.count] * len(ps), amsgrad=False, lr=rate,
                               beta1=self.betas[0], beta2=self.betas[1], weight_decay=decay,
                               eps=self.eps, maximize=False)

    def select(self, keep: list[int], params: list) -> "MemberAdam":
        """The optimiser of the members `keep` only, over their new leaf tensors `params`."""
        idx = torch.tensor(keep, device=self.params[0].device)
        return MemberAdam(params, [(m[idx].clone(), v[idx].clone()) for m, v in self.state],
                          int(self.count))


# -- stacked building blocks (leading run axis S) ---------------------------------------------
def _linear(x, W, b):
    """x (S, …, in) @ W (S, out, in)ᵀ + b (S, out), one batched matmul."""
    S, shape = x.shape[0], x.shape[1:-1]
    y = torch.baddbmm(b[:, None, :], x.reshape(S, -1, x.shape[-1]), W.mT)
    return y.reshape(S, *shape, W.shape[1])


def _mlp(P, name, x, norm: str = "none", act: str = "gelu"):
    """`baselines._mlp`: Linear → [LayerNorm] → GELU/ReLU → Linear."""
    h = _linear(x, P[f"{name}.0.weight"], P[f"{name}.0.bias"])
    last = 2
    if norm == "layernorm":
        w, b = P[f"{name}.1.weight"], P[f"{name}.1.bias"]  # (S, hidden)
        S, d = h.shape[0], h.shape[-1]
        flat = F.layer_norm(h.reshape(S, -1, d), (d,)) * w[:, None] + b[:, None]
        h, last = flat.reshape(h.shape), 3
    h = F.gelu(h) if act == "gelu" else F.relu(h)
    return _linear(h, P[f"{name}.{last}.weight"], P[f"{name}.{last}.bias"])


def _linear_nobias(x, W):
    """x (S, …, in) @ W (S, out, in)ᵀ, one batched matmul."""
    S, shape = x.shape[0], x.shape[1:-1]
    return torch.bmm(x.reshape(S, -1, x.shape[-1]), W.mT).reshape(S, *shape, W.shape[1])


def _layer_norm(x, w, b):
    """`nn.LayerNorm` over the last axis of x (S, …, d) with member weights w, b (S, d)."""
    view = (w.shape[0],) + (1,) * (x.dim() - 2) + (w.shape[-1],)
    return F.layer_norm(x, (x.shape[-1],)) * w.view(view) + b.view(view)


def _gather(table, idx):
    """table (S, n, …) indexed per member by idx (S, …) → (S, …, …)."""
    S, n = table.shape[:2]
    off = torch.arange(S, device=idx.device).reshape(S, *([1] * (idx.dim() - 1))) * n
    return table.reshape(S * n, *table.shape[2:])[idx + off]


def lstm(P, name, x):
    """Final hidden state of a 1-layer `nn.LSTM` (gate order i, f, g, o) over x (S, B, T, d):
    one batched matmul per step for every member's gates, or, above `VECTOR_MAX_WORK`, torch's
    fused LSTM kernel member by member (the kernel `nn.LSTM` runs)."""
    W_ih, W_hh = P[f"{name}.weight_ih_l0"], P[f"{name}.weight_hh_l0"]
    if x.shape[1] * W_hh.shape[-1] > VECTOR_MAX_WORK:
        return _lstm_fused(P, name, x)
    b_hh = P[f"{name}.bias_hh_l0"]
    xs = _linear(x, W_ih, P[f"{name}.bias_ih_l0"])  # (S, B, T, 4h): input part for every step
    S, B, n_steps, _ = xs.shape
    h = xs.new_zeros(S, B, W_hh.shape[-1])
    c = torch.zeros_like(h)
    for j in range(n_steps):
        i, f, g, o = (xs[:, :, j] + torch.baddbmm(b_hh[:, None, :], h, W_hh.mT)).chunk(4, -1)
        c = torch.sigmoid(f) * c + torch.sigmoid(i) * torch.tanh(g)
        h = torch.sigmoid(o) * torch.tanh(c)
    return h


def _lstm_fused(P, name, x):
    """`lstm` through `torch._VF.lstm`, the call `nn.LSTM.forward` makes, once per member."""
    weights = zip(*(P[f"{name}.{k}_l0"].unbind(0) for k in ("weight_ih", "weight_hh", "bias_ih", "bias_hh")))
    out = []
    for xi, w in zip(x.unbind(0), weights):
        h0 = xi.new_zeros(1, xi.shape[0], w[1].shape[-1])
        # (input, (h0, c0), weights, bias, layers, dropout, train, bidirectional, batch_first)
        _, h, _ = torch._VF.lstm(xi, (h0, h0), list(w), True, 1, 0.0, True, False, True)
        out.append(h[0])
    return torch.stack(out)


def gru(P, name, x):
    """Final hidden state of a 1-layer `nn.GRU` (gate order r, z, n) over x (S, B, T, d)."""
    W_ih, W_hh = P[f"{name}.weight_ih_l0"], P[f"{name}.weight_hh_l0"]
    b_hh = P[f"{name}.bias_hh_l0"]
    xs = _linear(x, W_ih, P[f"{name}.bias_ih_l0"])
    S, B, n_steps, _ = xs.shape
    h = xs.new_zeros(S, B, W_hh.shape[-1])
    for j in range(n_steps):
        xr, xz, xn = xs[:, :, j].chunk(3, -1)
        hr, hz, hn = torch.baddbmm(b_hh[:, None, :], h, W_hh.mT).chunk(3, -1)
        r, z = torch.sigmoid(xr + hr), torch.sigmoid(xz + hz)
        h = (1 - z) * torch.tanh(xn + r * hn) + z * h
    return h


def ortho(P, name, x):
    """Final hidden state of `baselines.OrthoRNN` over x (S, B, T, d): h ← tanh(W_x x + W_h h + b),
    W_h = base · exp(X.tril() − X.tril()ᵀ), torch's orthogonal parametrisation (its matrix_exp
    map, the one a square weight gets) computed for every member in one batched matrix_exp."""
    X = P[f"{name}.rec.parametrizations.weight.original"].tril()
    W = P[f"{name}.rec.parametrizations.weight.0.base"] @ torch.matrix_exp(X - X.mT)
    xs = _linear(x, P[f"{name}.inp.weight"], P[f"{name}.inp.bias"])
    h = xs.new_zeros(xs.shape[0], xs.shape[1], W.shape[-1])
    for j in range(xs.shape[2]):
        h = torch.tanh(xs[:, :, j] + torch.bmm(h, W.mT))
    return h


# -- the two model families, stacked ------------------------------------------------------------
class _Stack:
    """Stacked parameters of S freshly built models of one config (up to the seed)."""

    def __init__(self, cfgs, models, device: str = "cpu"):
        self.cfg, self.template = cfgs[0], models[0].to(device)
        # a shared parameter (UWM-JEPA's filter tying) has several names; the stack holds one
        # tensor per parameter, under every name it has
        names = list(models[0].state_dict())
        first: dict = {}
        self.canonical = {n: first.setdefault(id(p), n)
                          for n, p in models[0].named_parameters(remove_duplicate=False)}
        # a persistent buffer (the orthogonal parametrisation's base) is each member's constant
        buffers = [n for n in names if n not in self.canonical]
        self.canonical.update({n: n for n in buffers})
        states = [dict(m.named_parameters(remove_duplicate=False)) | {n: m.get_buffer(n) for n in buffers}
                  for m in models]
        own = {n: torch.stack([s[n].detach().to(device) for s in states])
               .requires_grad_(states[0][n].requires_grad) for n in set(self.canonical.values())}
        self.P = {n: own[c] for n, c in self.canonical.items()}
        # EMA pairs (target name, online name), from the model's own `target_modules`
        prefix = {id(m): n for n, m in models[0].named_modules(remove_duplicate=False)}
        self.ema = []
        if hasattr(models[0], "target_modules"):
            for online, target in models[0].target_modules():
                po, pt = prefix[id(online)], prefix[id(target)]
                self.ema += [(f"{pt}.{n}", f"{po}.{n}") for n, _ in online.named_parameters()]

    def own(self) -> dict:
        """One entry per parameter: its canonical name and stacked tensor."""
        return {n: self.P[n] for n in dict.fromkeys(self.canonical.values())}

    def trainable(self):
        return [p for p in self.own().values() if p.requires_grad]

    def select(self, keep: list[int]) -> dict:
        """New leaf tensors holding only the members `keep` (a diverged member is dropped)."""
        idx = torch.tensor(keep, device=next(iter(self.P.values())).device)
        own = {n: p.detach()[idx].clone().requires_grad_(p.requires_grad) for n, p in self.own().items()}
        return {n: own[c] for n, c in self.canonical.items()}

    def member_state(self, i: int) -> dict:
        return {n: p.detach()[i].cpu().clone() for n, p in self.P.items()}

    @torch.no_grad()
    def ema_update(self, weight: list[float]) -> None:
        """ξ ← ξ + w(θ − ξ) for every EMA pair, w = 1 − τ of each member: one fused lerp per
        distinct w over the rows of the members that have it (a lone run's `train.ema_update`)."""
        pairs = [(self.P[t].unbind(0), self.P[o].unbind(0)) for t, o in self.ema]
        groups: dict = {}
        for i, w in enumerate(weight):
            groups.setdefault(w, []).append(i)
        for w, members in groups.items():
            torch._foreach_lerp_([t[i] for t, _ in pairs for i in members],
                                 [o[i] for _, o in pairs for i in members], w)


    def clip(self, max_norm: list[float]) -> None:
        """`clip_grad_norm_` applied to each member alone: its own global norm, its own
        threshold (0: that member is not clipped), its own scale."""
        grads = [p.grad for p in self.trainable() if p.grad is not None]
        norms = torch.stack([g.flatten(1).square().sum(1) for g in grads]).sum(0).sqrt()  # (S,)
        limit = torch.tensor(max_norm, dtype=norms.dtype, device=norms.device)
        scale = torch.where(limit > 0, (limit / (norms + 1e-6)).clamp(max=1.0), 1.0)
        for g in grads:
            g.mul_(scale.reshape(-1, *([1] * (g.dim() - 1))))


class UWMStack(_Stack):
    """`UWMJEPA` (no learned head) with a run axis: the same operator tables, filter, predictor
    and readout, for S members at once."""

    def operators(self, target: bool = True):
        """`UWMJEPA.step_operators` for every member: one batched eigh for all S × 10 online
        U(a) and one for all S × 16 online K(o); the target encoder's tables (when `target`)
        by two more under no_grad, so that autograd records nothing of the frozen branch."""
        online = self._tables(("encoder.dyn", "predictor"), "encoder.A.theta")
        out = {"encoder": (online[0], online[1][:, 0]), "predictor": online[1][:, 1]}
        if target:
            with torch.no_grad():
                K, U = self._tables(("target_encoder.dyn",), "target_encoder.A.theta")
            out["target"] = (K, U[:, 0])
        return out

    def _tables(self, dyn: tuple, meas: str):
        """(K(o) ⊗ I_env for each token with the mask's identity, (S, vocab, d, d); U(a) of each
        generator pair in `dyn`, (S, len(dyn), actions, d, d)) of every member."""
        P, cfg = self.P, self.cfg.uwm
        S, d = P[meas].shape[0], cfg.d_sys * cfg.d_env
        theta = torch.stack([P[f"{m}.{h}.theta"] for m in dyn for h in ("H0", "H1")], 1)
        H01 = dm.hermitian_from_vector(theta, d).reshape(S, len(dyn), 2, d, d)
        a = self.template.predictor.a.to(H01.real.dtype)[None, None, :, None, None]
        H = H01[:, :, :1] + a * H01[:, :, 1:]  # (S, n, actions, d, d): H0 + a·H1
        U = dm.expm_hermitian(H.reshape(-1, d, d), -1j * cfg.dt).reshape(S, len(dyn), a.shape[2], d, d)
        K = dm.expm_hermitian(measurement_generators(dm.hermitian_from_vector(P[meas], cfg.d_sys), cfg),
                              shift=True)
        # K(o) ⊗ I_env for each bin, and the identity for the mask token (`lift_measurements`)
        eye = torch.eye(cfg.d_sys, dtype=K.dtype, device=K.device).expand(S, 1, cfg.d_sys, cfg.d_sys)
        return dm.lift(torch.cat([K, eye], 1), cfg.d_env), U

    def encode(self, tokens, actions, ops):
        """`UWMEncoder.forward` (`model.filter_state`, the same code) with per-run tables."""
        K, U = ops
        return filter_state(K, U, tokens, actions, self.template.encoder.mask_token, _gather)

    def predict(self, rho, actions, U):
        W = chain(_gather(U, actions))
        return W @ rho @ W.mH

    def latent(self, rho):
        return self.template.latent(rho)  # the readout is one matmul, any leading dims

    project_online = project_target = latent  # g_φ = identity (the engine's UWM has no head)

    def action_ratio(self) -> list[float]:
        """‖H1‖_F / ‖H0‖_F of every member's predictor (`ActionUnitary.ratio`)."""
        with torch.no_grad():
            d = self.cfg.uwm.d_sys * self.cfg.uwm.d_env
            n = [torch.linalg.matrix_norm(dm.hermitian_from_vector(self.P[f"predictor.{h}.theta"], d))
                 for h in ("H0", "H1")]
            return (n[1] / n[0]).tolist()


class VectorStack(_Stack):
    """`VectorJEPA` and `SupervisedControl` with a run axis."""

    def inputs(self, pre, tokens, actions):
        """`VectorEncoder.inputs`: emb(o_j) and the embedding of the action a_{j−1} into step j."""
        a0 = torch.full_like(actions[..., :1], self.template.encoder.a_pad)
        prev = torch.cat([a0, actions[..., : tokens.shape[-1] - 1]], -1)
        return torch.cat([_gather(self.P[f"{pre}.obs.weight"], tokens),
                          _gather(self.P[f"{pre}.act.weight"], prev)], -1)

    def encode(self, tokens, actions, target=False):
        pre = "target_encoder" if target else "encoder"
        enc = self.template.encoder
        kind = enc.cfg.encoder
        if kind == "mlp":
            W, n = enc.cfg.mlp_window, tokens.shape[-1]
            if n < W:
                pad = torch.full_like(tokens[..., :1], enc.mask_token).expand(*tokens.shape[:-1], W - n)
                tokens = torch.cat([pad, tokens], -1)
                actions = torch.cat([torch.full_like(pad, enc.a_pad), actions], -1)
            x = self.inputs(pre, tokens[..., -W:], actions[..., -(W - 1):] if W > 1 else actions[..., :0])
            return _mlp(self.P, f"{pre}.core", x.flatten(2))
        core = {"lstm": lstm, "gru": gru, "ortho": ortho}[kind]
        return core(self.P, f"{pre}.core", self.inputs(pre, tokens, actions))

    def _head(self, name, x):
        v = self.cfg.vector
        return _mlp(self.P, name, x, v.head_norm, v.head_act)

    def predict(self, z, actions, ops=None):
        """`VectorJEPA.predict`: the last of the k predicted latents, for every predictor."""
        kind, P = self.cfg.vector.predictor, self.P
        if kind == "transformer":
            return self._transformer(z, _gather(P["encoder.act.weight"], actions))[:, :, -1]
        rotations = self._rotations() if kind == "lie" else None
        for j in range(actions.shape[-1]):
            a = actions[..., j]
            if kind == "lie":  # `LiePredictor`: z ← exp(A0 + a·A1) z
                z = (_gather(rotations, a) @ z[..., None])[..., 0]
                continue
            e = _gather(P["encoder.act.weight"], a)
            if kind == "ssm":
                z = self._ssm(z, e)
            elif kind == "ode":
                z = self._ode(z, e)
            else:
                dz = self._head("predictor", torch.cat([z, e], -1))
                z = z + dz if kind == "residual" else dz
        return z

    def _rotations(self):
        """`LiePredictor.operators` of every member: (S, actions, d, d), one batched matrix_exp."""
        tpl, A0, A1 = self.template.predictor, self.P["predictor.A0"], self.P["predictor.A1"]
        S, d = A0.shape[0], tpl.d
        def skew(w):
            M = w.new_zeros(S, d, d)
            M[:, tpl.rows[0], tpl.rows[1]] = w
            return M - M.mT
        a = tpl.a.to(A0.dtype)[None, :, None, None]
        return torch.matrix_exp(skew(A0)[:, None] + a * skew(A1)[:, None])

    def _ssm(self, z, e):
        """`DiagonalSSM.forward` with member parameters (S, n) broadcast over the batch."""
        P, n = self.P, self.template.predictor.n
        mod = torch.exp(-torch.exp(P["predictor.nu"]))[:, None]
        cos, sin = mod * torch.cos(P["predictor.theta"])[:, None], mod * torch.sin(P["predictor.theta"])[:, None]
        re, im = z[..., :n], z[..., n:]
        return (torch.cat([cos * re - sin * im, sin * re + cos * im], -1)
                + _linear(e, P["predictor.B.weight"], P["predictor.B.bias"]))

    def _ode(self, z, e):
        """`ODEPredictor.forward`: torchdiffeq's fixed-step RK4 on the stacked state (each
        member's and each sample's derivative is its own: the solver is elementwise)."""
        from torchdiffeq import odeint

        tpl, v = self.template.predictor, self.cfg.vector
        f = lambda _, y: _mlp(self.P, "predictor.f", torch.cat([y, e], -1), v.head_norm, v.head_act)  # noqa: E731
        return odeint(f, z, tpl.t, method="rk4", options={"step_size": tpl.step_size})[-1]

    def _transformer(self, z, e):
        """`TransformerPredictor.forward` with a run axis: (S, B, k, d)."""
        from .baselines import sinusoidal_positions

        P, tpl = self.P, self.template.predictor
        x = torch.cat([z[:, :, None], _linear(e, P["predictor.action_in.weight"], P["predictor.action_in.bias"])], 2)
        S, B, n, d = x.shape
        x = x + sinusoidal_positions(n, d).to(x)
        h = _layer_norm(x, P["predictor.norm.weight"], P["predictor.norm.bias"])
        heads, dk = tpl.heads, tpl.d_key
        q = _linear_nobias(h, P["predictor.q.weight"]).view(S, B, n, heads, dk).transpose(2, 3)
        k = _linear_nobias(h, P["predictor.k.weight"]).view(S, B, n, heads, dk).transpose(2, 3)
        val = _linear_nobias(h, P["predictor.v.weight"]).view(S, B, n, heads, d // heads).transpose(2, 3)
        att = F.scaled_dot_product_attention(q, k, val, is_causal=True)
        return (x + att.transpose(2, 3).reshape(S, B, n, d))[:, :, 1:]

    def latent(self, z):
        return z

    def project_online(self, z):
        return self._head("predictor_head", self._head("projection", z))

    def project_target(self, z):
        with torch.no_grad():
            return self._head("target_projection", z)

    def logit(self, tokens, actions):
        """The supervised control's logit of 1[v_{t+K} > 0]."""
        z = self.encode(tokens, actions)
        return _linear(z, self.P["out.weight"], self.P["out.bias"])[..., 0]


# -- the ensemble training step (the paper's algorithm, with a run axis) ------------------------
def jepa_losses(cfg: T.TrainConfig, stack, batch, reg_weight=None) -> torch.Tensor:
    """The S members' losses (S,) of one step of `train.jepa_step`, before backward;
    `reg_weight`: each member's regulariser weight (S,) (default: `cfg.reg_weight` for all)."""
    ctx_tok, ctx_act, fed, tgt_tok, tgt_act = batch
    uwm = cfg.model == "uwm"
    # Step 0. operator tables, once per step for every member
    use_target = cfg.ema_tau > 0
    ops = stack.operators(target=use_target) if uwm else None
    # Step 1. encode the context (online) and the target sequence (EMA, no gradient)
    if cfg.online_sees_future:
        ctx_tok, ctx_act = tgt_tok, tgt_act
    if uwm:
        z_t = stack.encode(ctx_tok, ctx_act, ops["encoder"])
        with torch.no_grad():
            z_plus = stack.encode(tgt_tok, tgt_act, ops["target"] if use_target else ops["encoder"])
    else:
        z_t = stack.encode(ctx_tok, ctx_act)
        with torch.no_grad():
            z_plus = stack.encode(tgt_tok, tgt_act, target=use_target)
    # Step 2. predict k steps ahead
    z_hat = stack.predict(z_t, fed, ops["predictor"] if uwm else None)
    z_plus = T.project_target_state(cfg, z_hat, z_plus)
    # Step 3. the JEPA loss ‖ĥ − sg[h⁺]‖² per member (+ regulariser on the member's own batch)
    h_hat, h_plus = stack.project_online(z_hat), stack.project_target(z_plus)
    losses = T.jepa_loss(h_hat, h_plus, cfg.loss_norm)
    reg = T.REG_TERMS.get(cfg.regulariser)
    if reg is not None:
        weight = cfg.reg_weight if reg_weight is None else reg_weight
        losses = losses + weight * reg(*T.reg_inputs(cfg.regulariser, stack, z_t, z_hat,
                                                               z_plus, h_hat, h_plus, cfg.reg_on))
    return losses


def supervised_losses(cfg: T.TrainConfig, stack, batch, reg_weight=None) -> torch.Tensor:
    tok, act, y = batch
    logits = stack.logit(tok, act)
    return F.binary_cross_entropy_with_logits(logits, y, reduction="none").mean(-1)


def _stacked_batches(cfgs, rngs, streams=None):
    """One batch per member per step, stacked along the run axis. Each member's iterator is
    `train.batches` on its own generator: the stream a lone run of that seed sees (kept in
    `streams` on a testbed, as a lone run keeps it)."""
    make = T.supervised_batch if cfgs[0].model == "supervised" else T.jepa_batch
    iters = [T.batches(c, r, make, streams) for c, r in zip(cfgs, rngs)]
    for parts in zip(*iters):
        yield parts


def train_ensemble(cfgs: list[T.TrainConfig], quiet: bool = True, streams=None,
                   device: str = "cpu") -> list:
    """Train the configs (equal up to `MEMBER_SETTINGS` and `SIMULATOR_SETTINGS`) as one
    ensemble (`streams`: `train.batches`) on `device` (models are built and seeded on the CPU,
    as a lone run builds them, then moved).

    Returns, in order, (model, record) for every member, or None for a member that diverged
    (reported on the log; a lone run would have raised `train.TrainingDiverged`)."""
    keys = {group_key(c) for c in cfgs}
    if None in keys or len(keys) != 1:
        raise ValueError("an ensemble needs compatible configs that differ only in their seed and "
                         "member settings (ensemble.MEMBER_SETTINGS, ensemble.SIMULATOR_SETTINGS)")
    if len(set(cfgs)) != len(cfgs):
        raise ValueError("an ensemble's members need distinct configs")
    cfg = cfgs[0]
    models, rngs = [], []
    for c in cfgs:  # exactly the lone run's start: seed, generator, model
        provenance.set_determinism(c.seed, c.threads)
        rngs.append(np.random.default_rng(c.seed))
        models.append(T.build_model(c))
    stack = (UWMStack if cfg.model == "uwm" else VectorStack)(cfgs, models, device)
    losses_fn = supervised_losses if cfg.model == "supervised" else jepa_losses
    opt = MemberAdam(stack.trainable())
    alive = list(range(len(cfgs)))  # member indices still training, in stack order
    curves = [[] for _ in cfgs]
    ratio = [[[0, r]] for r in stack.action_ratio()] if cfg.model == "uwm" else None
    t0 = time.perf_counter()
    bar = T.progress(cfg, quiet, desc=f"{cfg.model}/{cfg.target}/{cfg.regulariser} ×{len(cfgs)}")
    with bar:
        for step, parts in enumerate(_stacked_batches(cfgs, rngs, streams)):
            while alive:
                live = [cfgs[i] for i in alive]
                batch = tuple(torch.stack([parts[i][f] for i in alive]).to(device)
                              for f in range(len(parts[0])))
                reg_weight = torch.tensor([c.reg_weight for c in live], device=device)
                losses = losses_fn(cfg, stack, batch, reg_weight)
                bad = [i for i, ok in zip(alive, torch.isfinite(losses.detach()).tolist()) if not ok]
                if not bad:
                    break
                for i in bad:
                    log.warning("ensemble member seed %d diverged at step %d (loss %s); dropped, "
                                "the other members go on", cfgs[i].seed, step,
                                losses[alive.index(i)].item())
                opt, alive = _drop(stack, opt, alive, bad), [i for i in alive if i not in bad]
            if not alive:
                break
            opt.zero_grad(set_to_none=True)
            losses.sum().backward()  # member i's parameters reach only member i's loss
            live = [cfgs[i] for i in alive]
            if any(c.grad_clip for c in live):
                stack.clip([c.grad_clip for c in live])
            opt.step([c.lr_at(step) for c in live], [c.weight_decay for c in live])
            # Step 4. ξ ← τξ + (1−τ)θ for every member at once, each at its own τ
            if stack.ema:
                stack.ema_update([1 - c.tau_at(step + 1) for c in live])
            bar.update()
            # Step 5. log every member
            if step % cfg.log_every == 0 or step == cfg.steps - 1:
                for i, v in zip(alive, losses.detach().tolist()):
                    curves[i].append([step, v])
                if ratio is not None:
                    for i, r in zip(alive, stack.action_ratio()):
                        ratio[i].append([step + 1, r])
    wall = time.perf_counter() - t0
    out = [None] * len(cfgs)
    for pos, i in enumerate(alive):
        model = models[i].cpu()  # a record and its weights live on the CPU (`runs.save_run`)
        model.load_state_dict(stack.member_state(pos))
        if not T.weights_finite(model):  # the last update, after the last loss check
            log.warning("ensemble member seed %d: the weights became NaN or infinite in the last "
                        "update; no record is written", cfgs[i].seed)
            continue
        record = T.run_record(cfgs[i], model, curves[i], wall / len(cfgs), device)
        record["ensemble"] = {"size": len(cfgs), "seeds": [c.seed for c in cfgs],
                              "member_settings": varying(cfgs), "wall_time_s": wall}
        if cfg.model == "uwm":
            record["h1_h0_ratio"] = model.action_ratio()
            record["commutator_ratio"] = model.commutator_ratio()
            record["ratio_curve"] = ratio[i]
        out[i] = (model, record)
    return out


def varying(cfgs) -> list[str]:
    """The member settings in which an ensemble's members differ (besides the seed)."""
    out = [f for f in MEMBER_SETTINGS[1:] if len({getattr(c, f) for c in cfgs}) > 1]
    return out + [f"env.{f}" for f in SIMULATOR_SETTINGS if len({getattr(c.env, f) for c in cfgs}) > 1]


def _drop(stack, opt, alive, bad):
    """Remove the diverged members from the stack and from Adam's state; returns a new optimiser."""
    keep = [pos for pos, i in enumerate(alive) if i not in bad]
    stack.P = stack.select(keep)
    return opt.select(keep, stack.trainable())
