"""Ensemble training: S runs of one model kind trained together, as one vectorised run.

At the paper's batch of 8 a training step is mostly dispatch overhead, so S runs whose configs
differ only in their seed are stacked along a leading *run axis* and stepped together:

- every parameter is one tensor of shape (S, …), initialised member by member exactly as a
  lone run initialises it (same torch seed, same `train.build_model`);
- every member draws its own batches from its own generator (`train.batches`), so member i
  sees exactly the stream it would see alone;
- the loss is the sum of the members' losses. Member i's parameters enter only member i's
  loss, so the gradient of the sum is each member's own gradient; Adam, weight decay and the
  EMA are elementwise, so one optimiser step serves every member and nothing couples them
  (no global-norm clipping, no statistics across members: every batch statistic of a
  regulariser is taken over a member's own batch, dim −2);
- a member whose loss turns NaN/inf is reported and dropped; the others go on.

The forward passes below mirror `UWMJEPA` and `VectorJEPA` operation by operation with the run
axis in front; `tests/test_ensemble.py` checks a member against the same config trained alone
by `train.train`, and that a member does not depend on who else is in its ensemble. After
training each member is unstacked into an ordinary model and gets the ordinary record.
"""
from __future__ import annotations

import logging
import time
from dataclasses import replace

import numpy as np
import torch
import torch.nn.functional as F

from . import density as dm
from . import provenance
from . import train as T
from .model import chain, filter_state, measurement_generators

log = logging.getLogger(__name__)

MODELS = ("uwm", "lstm", "gru", "mlp", "supervised")
"""Model kinds the engine stacks; the orthogonal RNN (a parametrised weight) and UWM variants
with a learned head g_φ train alone through `train.train`."""


VECTOR_MAX_WORK = 8 * 32
"""Largest batch × hidden for which a stacked recurrent cell beats `nn.LSTM` run alone (measured
on this machine, one thread, fwd + bwd over 20 steps: at hidden 12, batch 8, ten stacked runs
cost 3.2 ms against 4.4 ms alone; at hidden 63, batch 64, three cost 21.6 against 8.0 ms). Larger
runs (the supervised control's batch 64, Table S2's hidden 63 and 255) train alone."""


def compatible(cfg: T.TrainConfig) -> bool:
    """Whether `cfg` can be trained as an ensemble member (and is cheaper that way)."""
    if cfg.model not in MODELS:
        return False
    if cfg.model == "uwm":
        u = cfg.uwm
        return u.head == "none" and u.encoder_actions and u.dtype == "complex64"
    if cfg.batch * cfg.vector.hidden > VECTOR_MAX_WORK:
        return False
    return cfg.model == "supervised" or cfg.vector.predictor in ("mlp", "residual")


def group_key(cfg: T.TrainConfig):
    """Configs with equal keys differ only in their seed and can share an ensemble."""
    return replace(cfg, seed=0) if compatible(cfg) else None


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


def _gather(table, idx):
    """table (S, n, …) indexed per member by idx (S, …) → (S, …, …)."""
    S, n = table.shape[:2]
    off = torch.arange(S).reshape(S, *([1] * (idx.dim() - 1))) * n
    return table.reshape(S * n, *table.shape[2:])[idx + off]


def lstm(P, name, x):
    """Final hidden state of a 1-layer `nn.LSTM` (gate order i, f, g, o) over x (S, B, T, d)."""
    W_ih, W_hh = P[f"{name}.weight_ih_l0"], P[f"{name}.weight_hh_l0"]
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


# -- the two model families, stacked ------------------------------------------------------------
class _Stack:
    """Stacked parameters of S freshly built models of one config (up to the seed)."""

    def __init__(self, cfgs, models):
        self.cfg, self.template = cfgs[0], models[0]
        # a shared parameter (UWM-JEPA's filter tying) has several names; the stack holds one
        # tensor per parameter, under every name it has
        names = list(models[0].state_dict())
        first: dict = {}
        self.canonical = {n: first.setdefault(id(p), n)
                          for n, p in models[0].named_parameters(remove_duplicate=False)}
        if set(names) != set(self.canonical):  # buffers would need stacking too; none has one
            raise ValueError(f"{self.cfg.model}: state entries that are not parameters: "
                             f"{sorted(set(names) - set(self.canonical))}")
        states = [dict(m.named_parameters(remove_duplicate=False)) for m in models]
        own = {n: torch.stack([s[n].detach() for s in states]).requires_grad_(states[0][n].requires_grad)
               for n in set(self.canonical.values())}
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
        idx = torch.tensor(keep)
        own = {n: p.detach()[idx].clone().requires_grad_(p.requires_grad) for n, p in self.own().items()}
        return {n: own[c] for n, c in self.canonical.items()}

    def member_state(self, i: int) -> dict:
        return {n: p.detach()[i].clone() for n, p in self.P.items()}

    def clip(self, max_norm: float) -> None:
        """`clip_grad_norm_` applied to each member alone: its own global norm, its own scale."""
        grads = [p.grad for p in self.trainable() if p.grad is not None]
        norms = torch.stack([g.flatten(1).square().sum(1) for g in grads]).sum(0).sqrt()  # (S,)
        scale = (max_norm / (norms + 1e-6)).clamp(max=1.0)
        for g in grads:
            g.mul_(scale.reshape(-1, *([1] * (g.dim() - 1))))


class UWMStack(_Stack):
    """`UWMJEPA` (no learned head) with a run axis: the same operator tables, filter, predictor
    and readout, for S members at once."""

    def operators(self):
        """`UWMJEPA.step_operators` for every member: one batched eigh for all S × 15 U(a) and
        one for all S × 2 × 16 K(o)."""
        P, cfg = self.P, self.cfg.uwm
        S, d = next(iter(P.values())).shape[0], cfg.d_sys * cfg.d_env
        names = [f"{m}.{h}.theta" for m in ("encoder.dyn", "predictor", "target_encoder.dyn")
                 for h in ("H0", "H1")]
        theta = torch.stack([P[n] for n in names], 1)  # (S, 6, d²)
        H01 = dm.hermitian_from_vector(theta, d).reshape(S, 3, 2, d, d)
        a = self.template.predictor.a.to(H01.real.dtype)[None, None, :, None, None]
        H = H01[:, :, :1] + a * H01[:, :, 1:]  # (S, 3, 5, d, d): H0 + a·H1
        U = dm.expm_hermitian(H.reshape(-1, d, d), -1j * cfg.dt).reshape(S, 3, a.shape[2], d, d)
        A = torch.cat([P["encoder.A.theta"], P["target_encoder.A.theta"]], 1)  # (S, 2·bins, 64)
        K = dm.expm_hermitian(measurement_generators(dm.hermitian_from_vector(A, cfg.d_sys), cfg),
                              shift=True)
        bins = P["encoder.A.theta"].shape[1]
        # K(o) ⊗ I_env for each bin, and the identity for the mask token (`lift_measurements`)
        eye = torch.eye(cfg.d_sys, dtype=K.dtype).expand(S, 1, cfg.d_sys, cfg.d_sys)
        K_enc = dm.lift(torch.cat([K[:, :bins], eye], 1), cfg.d_env)
        K_tgt = dm.lift(torch.cat([K[:, bins:].detach(), eye], 1), cfg.d_env)
        return {"encoder": (K_enc, U[:, 0]), "predictor": U[:, 1],
                "target": (K_tgt, U[:, 2].detach())}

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
        core = {"lstm": lstm, "gru": gru}[kind]
        return core(self.P, f"{pre}.core", self.inputs(pre, tokens, actions))

    def _head(self, name, x):
        v = self.cfg.vector
        return _mlp(self.P, name, x, v.head_norm, v.head_act)

    def predict(self, z, actions, ops=None):
        residual = self.cfg.vector.predictor == "residual"
        for j in range(actions.shape[-1]):
            a = _gather(self.P["encoder.act.weight"], actions[..., j])
            dz = self._head("predictor", torch.cat([z, a], -1))
            z = z + dz if residual else dz
        return z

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
def jepa_losses(cfg: T.TrainConfig, stack, batch) -> torch.Tensor:
    """The S members' losses (S,) of one step of `train.jepa_step`, before backward."""
    ctx_tok, ctx_act, fed, tgt_tok, tgt_act = batch
    uwm = cfg.model == "uwm"
    # Step 0. operator tables, once per step for every member
    ops = stack.operators() if uwm else None
    # Step 1. encode the context (online) and the target sequence (EMA, no gradient)
    if cfg.online_sees_future:
        ctx_tok, ctx_act = tgt_tok, tgt_act
    use_target = cfg.ema_tau > 0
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
        losses = losses + cfg.reg_weight * reg(*T.reg_inputs(cfg.regulariser, stack, z_t, z_hat,
                                                               z_plus, h_hat, h_plus, cfg.reg_on))
    return losses


def supervised_losses(cfg: T.TrainConfig, stack, batch) -> torch.Tensor:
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


def train_ensemble(cfgs: list[T.TrainConfig], quiet: bool = True, streams=None) -> list:
    """Train the configs (equal up to the seed) as one ensemble (`streams`: `train.batches`).

    Returns, in order, (model, record) for every member, or None for a member that diverged
    (reported on the log; a lone run would have raised `train.TrainingDiverged`)."""
    keys = {group_key(c) for c in cfgs}
    if None in keys or len(keys) != 1:
        raise ValueError("an ensemble needs compatible configs that differ only in their seed")
    if len({c.seed for c in cfgs}) != len(cfgs):
        raise ValueError("an ensemble's members need distinct seeds")
    cfg = cfgs[0]
    models, rngs = [], []
    for c in cfgs:  # exactly the lone run's start: seed, generator, model
        provenance.set_determinism(c.seed, c.threads)
        rngs.append(np.random.default_rng(c.seed))
        models.append(T.build_model(c))
    stack = (UWMStack if cfg.model == "uwm" else VectorStack)(cfgs, models)
    losses_fn = supervised_losses if cfg.model == "supervised" else jepa_losses
    opt = T.optimiser(cfg, stack.trainable())
    alive = list(range(len(cfgs)))  # member indices still training, in stack order
    curves = [[] for _ in cfgs]
    ratio = [[[0, r]] for r in stack.action_ratio()] if cfg.model == "uwm" else None
    t0 = time.perf_counter()
    bar = T.progress(cfg, quiet, desc=f"{cfg.model}/{cfg.target}/{cfg.regulariser} ×{len(cfgs)}")
    with bar:
        for step, parts in enumerate(_stacked_batches(cfgs, rngs, streams)):
            while alive:
                batch = tuple(torch.stack([parts[i][f] for i in alive]) for f in range(len(parts[0])))
                losses = losses_fn(cfg, stack, batch)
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
            if cfg.grad_clip:
                stack.clip(cfg.grad_clip)
            if cfg.warmup:
                for g in opt.param_groups:
                    g["lr"] = cfg.lr_at(step)
            opt.step()
            # Step 4. ξ ← τξ + (1−τ)θ for every member at once
            if stack.ema:
                with torch.no_grad():
                    tgt = [stack.P[t] for t, _ in stack.ema]
                    torch._foreach_lerp_(tgt, [stack.P[o] for _, o in stack.ema],
                                         1 - cfg.tau_at(step + 1))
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
        model = models[i]
        model.load_state_dict(stack.member_state(pos))
        if not T.weights_finite(model):  # the last update, after the last loss check
            log.warning("ensemble member seed %d: the weights became NaN or infinite in the last "
                        "update; no record is written", cfgs[i].seed)
            continue
        record = T.run_record(cfgs[i], model, curves[i], wall / len(cfgs))
        record["ensemble"] = {"size": len(cfgs), "seeds": [c.seed for c in cfgs],
                              "wall_time_s": wall}
        if cfg.model == "uwm":
            record["h1_h0_ratio"] = model.action_ratio()
            record["commutator_ratio"] = model.commutator_ratio()
            record["ratio_curve"] = ratio[i]
        out[i] = (model, record)
    return out


def _drop(stack, opt, alive, bad):
    """Remove the diverged members from the stack and from Adam's state; returns a new optimiser."""
    keep = [pos for pos, i in enumerate(alive) if i not in bad]
    old = stack.own()
    stack.P = stack.select(keep)
    new_opt = T.optimiser(stack.cfg, stack.trainable())
    idx = torch.tensor(keep)
    for n, p in stack.own().items():
        st = opt.state.get(old[n])
        if p.requires_grad and st:
            new_opt.state[p] = {k: (v if v.dim() == 0 else v[idx].clone()) for k, v in st.items()}
    return new_opt
