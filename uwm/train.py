"""One training loop for every JEPA in the package, and the supervised control's loop.

A run is fully described by a frozen `TrainConfig`. `train(cfg)` returns the trained model and a
JSON-able record. This module is the loop and nothing else: the run cache and the planner that
trains many runs as ensembles stand above it, in `uwm.runs`, and the ensemble engine that
stacks runs reuses its parts (`uwm.ensemble`).
"protocol §N" refers to the package's protocol document, docs/protocol.md.
"""
from __future__ import annotations

import hashlib
import json
import logging
import math
import os
import sys
import time
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F
from tqdm import tqdm

from . import provenance, testbeds
from .alphabet import Alphabet
from .baselines import SupervisedControl, VectorConfig, VectorJEPA, parameter_counts
from .env import EnvConfig, counterfactual, sample_actions, trajectories
from .model import UWMConfig, UWMJEPA

log = logging.getLogger(__name__)

from .kinds import MODELS, REGULARISERS, TARGETS  # noqa: F401  (the config's vocabulary)


UWM_LR = 3e-3
"""UWM-JEPA's learning rate (choose, against the authors' 3e-4): in development runs of 5000
steps at batch 8 the filter learned faster at 3e-3. Notebook 05 keeps runs at 3e-4 and 1e-3 as
protocol rows (`ours_table_indicator_all`), so the comparison is in the data."""


def default_lr(model: str) -> float:
    """3e-4 (the authors' records) for every model but UWM-JEPA; 1e-3 for the supervised
    control (protocol §3); `UWM_LR` for UWM-JEPA."""
    return {"uwm": UWM_LR, "supervised": 1e-3}.get(model, 3e-4)


class TrainingDiverged(RuntimeError):
    """The loss turned NaN or infinite."""


@dataclass(frozen=True)
class TrainConfig:
    """One training run (protocol §2 defaults: 5000 steps, batch 8, Adam, lr 3e-4, wd 1e-5, τ 0.99)."""

    model: str = "uwm"
    """uwm | lstm | gru | ortho | mlp | supervised"""
    target: str = "counterfactual"
    """teacher (EMA encoder on the observed future) | counterfactual (EMA encoder on
    o≤t ‖ Sim(s_t, ã), predictor fed ã) | passive (a = 0 everywhere) | label (supervised control)"""
    regulariser: str = "ema_only"
    """none (stop-gradient target = online encoder, τ = 0) | contrastive (τ = 0 plus InfoNCE) |
    ema_only | ema_vicreg | ema_barlow | ema_logdet (EMA target τ plus the named term)"""
    steps: int = 5000
    """optimisation steps (fact)"""
    batch: int = 8
    """batch size (fact)"""
    lr: float = 3e-4
    """Adam learning rate (fact for the JEPAs; the supervised control uses 1e-3)"""
    weight_decay: float = 1e-5
    """Adam's (coupled, L2) weight decay (fact)"""
    tau: float = 0.99
    """EMA rate ξ ← τξ + (1−τ)θ (fact)"""
    horizon: int = 5
    """trained horizon k (fact)"""
    reg_weight: float = 0.1
    """weight of the regulariser term (choose)"""
    online_sees_future: bool = False
    """teacher-forcing variant: the online encoder also reads o≤t+k (the target's input), so the
    predictor has nothing left to predict (a candidate explanation of the paper's inert H1)"""
    fed_actions: str = "true"
    """true: the predictor is fed the actions that produced the target | random: fresh uniform
    actions drawn independently of the target (teacher target only): a protocol in which the
    fed actions carry no information about the future, so the action term has nothing to
    learn (another candidate explanation of the paper's inert H1)"""
    loss_norm: str = "none"
    """none: ‖ĥ − sg[h⁺]‖² as the paper writes it | l2: the same on L2-normalised ĥ and h⁺
    (BYOL's form) (choose)"""
    target_projection: str = "none"
    """none: the target latent h⁺ as the paper defines it | orbit: Corollary S2's
    orbit-projected target, σ's eigenvectors with ρ̂'s spectrum (computed under stop-gradient
    from the detached prediction), so no unitary floor separates prediction and target (ours,
    UWM-JEPA only; the paper never trains with it)"""
    reg_on: str = "default"
    """where the regulariser acts: default (VICReg and log-det on the online context latent,
    Barlow on predicted vs target latent, InfoNCE in the loss space; see `reg_inputs`) |
    latent (the predicted and target latents) | projection (ĥ and h⁺) (choose; a tuning axis)"""
    warmup: int = 0
    """linear learning-rate warm-up over this many steps; 0: none (choose; a tuning axis)"""
    tau_schedule: str = "constant"
    """constant: τ throughout | cosine: BYOL's τ_t = 1 − (1 − τ)(cos(πt/T) + 1)/2, rising to 1
    (choose; a tuning axis)"""
    grad_clip: float = 0.0
    """clip the run's gradient to this global norm; 0: no clipping (choose; a tuning axis).
    In an ensemble the norm is each member's own"""
    seed: int = 42
    """seeds torch and the trajectory generator"""
    threads: int = 1
    """torch threads: results are bit-identical only at a fixed count (protocol §7)"""
    log_every: int = 50
    """loss-curve resolution (steps)"""
    env: EnvConfig = field(default_factory=EnvConfig)
    """the spring's simulator; on every testbed also the windows (context length, now, horizon)"""
    testbed: str = "spring"
    """where the training episodes come from (`uwm.testbeds.NAMES`): spring (`env`, exactly as
    before testbeds existed) | ring | cartpole | cartpole_reject | pendulum (protocol §13)"""
    uwm: UWMConfig = field(default_factory=UWMConfig)
    """UWM-JEPA shapes (used when model = uwm)"""
    vector: VectorConfig = field(default_factory=VectorConfig)
    """vector-JEPA shapes (used for lstm / gru / ortho / mlp / supervised; encoder is set from model)"""

    def __post_init__(self):
        checks = [
            (self.model in MODELS, f"unknown model {self.model!r}; choose one of {', '.join(MODELS)}"),
            (self.target in TARGETS, f"unknown target {self.target!r}; choose one of {', '.join(TARGETS)}"),
            (self.regulariser in REGULARISERS,
             f"unknown regulariser {self.regulariser!r}; choose one of {', '.join(REGULARISERS)}"),
            (self.steps > 0, f"steps must be positive, got {self.steps}"),
            (self.batch > 1, f"batch must be at least 2, got {self.batch}"),
            (self.lr > 0, f"lr must be positive, got {self.lr}"),
            (self.horizon > 0, f"horizon must be positive, got {self.horizon}"),
            (self.loss_norm in ("none", "l2"), f"unknown loss_norm {self.loss_norm!r}; choose none or l2"),
            (self.fed_actions in ("true", "random"),
             f"unknown fed_actions {self.fed_actions!r}; choose true or random"),
            (self.fed_actions == "true" or self.target == "teacher",
             "fed_actions 'random' is a teacher-target protocol"),
            ((self.model == "supervised") == (self.target == "label"),
             "the supervised control trains on target 'label', and only it does"),
            (self.target_projection in ("none", "orbit"),
             f"unknown target_projection {self.target_projection!r}; choose none or orbit"),
            (self.target_projection == "none" or self.model == "uwm",
             "target_projection 'orbit' needs a density-matrix latent (model uwm)"),
            (self.reg_on in ("default", "latent", "projection"),
             f"unknown reg_on {self.reg_on!r}; choose default, latent or projection"),
            (self.warmup >= 0, f"warmup must be at least 0, got {self.warmup}"),
            (self.tau_schedule in ("constant", "cosine"),
             f"unknown tau_schedule {self.tau_schedule!r}; choose constant or cosine"),
            (self.grad_clip >= 0, f"grad_clip must be at least 0, got {self.grad_clip}"),
            (self.testbed in testbeds.NAMES,
             f"unknown testbed {self.testbed!r}; choose one of {', '.join(testbeds.NAMES)}"),
            (self.testbed == "spring" or self.model != "supervised",
             "the supervised control trains on the spring only"),
            (self.testbed == "spring" or self.target in ("counterfactual", "teacher"),
             "on a testbed the target is counterfactual or teacher (the passive target and the "
             "supervised label are the spring's)"),
        ]
        for ok, msg in checks:
            if not ok:
                raise ValueError(msg)

    @property
    def alphabet(self) -> Alphabet:
        """The token and action alphabets the models are built from (the testbed's)."""
        return Alphabet.spring(self.env) if self.testbed == "spring" else testbeds.get(self.testbed).alphabet

    @property
    def ema_tau(self) -> float:
        return 0.0 if self.regulariser in ("none", "contrastive") else self.tau

    def tau_at(self, step: int) -> float:
        """The EMA rate after `step` updates (`tau_schedule`)."""
        tau = self.ema_tau
        if self.tau_schedule == "cosine" and tau > 0:
            return 1 - (1 - tau) * (math.cos(math.pi * step / self.steps) + 1) / 2
        return tau

    def lr_at(self, step: int) -> float:
        """The learning rate of update `step` (linear warm-up, then constant)."""
        return self.lr * min(1.0, (step + 1) / self.warmup) if self.warmup else self.lr

    def to_dict(self) -> dict:
        return asdict(self)

    @staticmethod
    def from_dict(d: dict) -> "TrainConfig":
        d = dict(d)
        d["env"] = EnvConfig(**d["env"])
        d["uwm"] = UWMConfig(**d["uwm"])
        d["vector"] = VectorConfig(**d["vector"])
        return TrainConfig(**d)


def build_model(cfg: TrainConfig):
    """The model a config names, freshly initialised from the current torch seed."""
    if cfg.model == "uwm":
        return UWMJEPA(cfg.uwm, cfg.alphabet)
    if cfg.model == "supervised":
        return SupervisedControl(cfg.vector.hidden, cfg.alphabet)
    return VectorJEPA(replace(cfg.vector, encoder=cfg.model), cfg.alphabet)


# -- regularisers on the online prediction ĥ (…, B, d) and the target h⁺ (…, B, d) ------------
# Every statistic is over the batch axis −2 only: leading axes (the ensemble's run axis) are
# independent runs, and nothing may mix them.
def _cov(h):
    """Unbiased covariance over the batch, (…, d, d) (torch.cov of each (B, d) slice)."""
    hc = h - h.mean(-2, keepdim=True)
    return hc.mT @ hc / (h.shape[-2] - 1)


def _off_diagonal(c):
    return c - torch.diag_embed(torch.diagonal(c, dim1=-2, dim2=-1))


def _vicreg(h, h_plus):
    std = torch.sqrt(h.var(-2) + 1e-4)
    return F.relu(1 - std).mean(-1) + (_off_diagonal(_cov(h)) ** 2).sum((-2, -1)) / h.shape[-1]


def _barlow(h, h_plus, lam=5e-3):
    z1 = (h - h.mean(-2, keepdim=True)) / (h.std(-2, keepdim=True) + 1e-4)
    z2 = (h_plus - h_plus.mean(-2, keepdim=True)) / (h_plus.std(-2, keepdim=True) + 1e-4)
    c = z1.mT @ z2 / h.shape[-2]
    on = ((1 - torch.diagonal(c, dim1=-2, dim2=-1)) ** 2).sum(-1)
    return on + lam * (_off_diagonal(c) ** 2).sum((-2, -1))


def _logdet(h, h_plus, eps=1e-3):
    c = _cov(h) + eps * torch.eye(h.shape[-1], device=h.device)
    return -torch.logdet(c) / h.shape[-1]


def _infonce(h, h_plus, temperature=0.1):
    logits = -torch.cdist(h, h_plus) ** 2 / temperature  # (…, B, B)
    B = h.shape[-2]
    target = torch.arange(B, device=h.device).expand(logits.shape[:-1])
    return F.cross_entropy(logits.reshape(-1, B), target.reshape(-1),
                           reduction="none").reshape(logits.shape[:-1]).mean(-1)


def reg_inputs(name, model, z_t, z_hat, z_plus, h_hat, h_plus, where: str = "default"):
    """What each regulariser sees. By default VICReg and log-det act on the online context
    latent (its variance and covariance across the batch); Barlow Twins correlates the
    predicted and the target latent; InfoNCE contrasts ĥ with the batch's h⁺ in the loss
    space. `where` = latent or projection puts any of them on (predicted, target) latents or
    on (ĥ, h⁺) instead."""
    if where == "projection":
        return h_hat, h_plus
    if where == "latent":
        with torch.no_grad():
            target = model.latent(z_plus)
        return model.latent(z_hat), target
    if name in ("ema_vicreg", "ema_logdet"):
        z = model.latent(z_t)
        return z, z
    if name == "ema_barlow":
        with torch.no_grad():
            target = model.latent(z_plus)
        return model.latent(z_hat), target
    return h_hat, h_plus


REG_TERMS = {"ema_vicreg": _vicreg, "ema_barlow": _barlow, "ema_logdet": _logdet,
             "contrastive": _infonce}


def jepa_loss(h_hat, h_plus, norm: str = "none"):
    """‖ĥ − sg[h⁺]‖² summed over features, mean over the batch axis −2 (h⁺ is already
    detached); one value per leading index (a scalar for one run, (S,) for an ensemble)."""
    if norm == "l2":
        h_hat, h_plus = F.normalize(h_hat, dim=-1), F.normalize(h_plus, dim=-1)
    return ((h_hat - h_plus) ** 2).sum(-1).mean(-1)


DATA_CHUNK = 250
"""Training batches are simulated this many steps at a time (one vectorised call instead of
one per step); the chunk fixes the order of draws from the run's generator, so changing it
changes every number."""


def jepa_batch(cfg: TrainConfig, rng: np.random.Generator, n: int | None = None):
    """Tensors for JEPA steps: online context, fed actions, target sequence (n examples,
    default one batch).

    teacher: the target encoder reads the observed future, the predictor the true actions.
    counterfactual: fresh ã per example; the target reads o≤t ‖ Sim(s_t, ã), the predictor ã.
    passive: the spring runs with a = 0; the predictor is fed zero actions.
    On a testbed other than the spring the same three targets, from the testbed's episodes."""
    e, k, n = cfg.env, cfg.horizon, n or cfg.batch
    t = e.t_now
    if cfg.testbed != "spring":
        return _testbed_batch(cfg, testbeds.get(cfg.testbed), rng, n)
    if cfg.target == "counterfactual":
        b = trajectories(e, n, t + 1, rng)
        fed = sample_actions(rng, (n, k))
        full = counterfactual(e, b, t, fed, rng)
    else:
        full = trajectories(e, n, t + k + 1, rng, passive=cfg.target == "passive")
        fed = full.actions[:, t : t + k]
        if cfg.fed_actions == "random":  # independent of the future the target encodes
            fed = sample_actions(rng, fed.shape)
    T = torch.from_numpy
    return (T(full.tokens[:, : t + 1]), T(full.actions[:, :t]), T(np.ascontiguousarray(fed)),
            T(full.tokens[:, : t + k + 1]), T(full.actions[:, : t + k]))


def _testbed_batch(cfg: TrainConfig, tb, rng: np.random.Generator, n: int):
    """`jepa_batch` on a testbed: its episodes, its counterfactual Sim(s_t, ã), its alphabet."""
    t, k = cfg.env.t_now, cfg.horizon
    if cfg.target == "counterfactual":
        ep = tb.sample(n, t + 1, rng)
        fed = rng.integers(0, tb.n_actions, (n, k), dtype=np.int64)
        full = tb.counterfactual(ep, t, fed, rng)
    else:
        full = tb.sample(n, t + k + 1, rng)
        fed = full.actions[:, t : t + k]
        if cfg.fed_actions == "random":
            fed = rng.integers(0, tb.n_actions, fed.shape, dtype=np.int64)
    T = torch.from_numpy
    return (T(np.ascontiguousarray(full.tokens[:, : t + 1])), T(np.ascontiguousarray(full.actions[:, :t])),
            T(np.ascontiguousarray(fed)), T(np.ascontiguousarray(full.tokens[:, : t + k + 1])),
            T(np.ascontiguousarray(full.actions[:, : t + k])))


def batches(cfg: TrainConfig, rng: np.random.Generator, make=None, streams: Path | None = None):
    """The run's `cfg.steps` training batches, simulated `DATA_CHUNK` steps at a time.

    `streams`: a folder for testbed streams (`stream_file`). A testbed's simulator can cost more
    than a model's updates (POPGym steps its environments in Python, one episode at a time), and
    every model trained on the same seed sees the same stream, so the first run keeps the whole
    stream there and the others read it back: the same arrays, bit for bit (tested)."""
    make = make or jepa_batch
    sizes = [min(DATA_CHUNK, cfg.steps - start) for start in range(0, cfg.steps, DATA_CHUNK)]
    if streams is not None and cfg.testbed != "spring" and make is jepa_batch:
        chunks = _kept_stream(cfg, rng, sizes, Path(streams))
    else:
        chunks = (make(cfg, rng, n * cfg.batch) for n in sizes)
    for n, chunk in zip(sizes, chunks):
        for i in range(n):
            yield tuple(x[i * cfg.batch : (i + 1) * cfg.batch] for x in chunk)


def stream_file(cfg: TrainConfig, streams: Path) -> Path:
    """Where a testbed run's training stream is kept: named by everything the stream depends on
    (the testbed, the seed, the batch and step counts, the windows, the target and the fed
    actions; the folder itself is per code version, `uwm.runs.streams_dir`), not by the model."""
    what = {"testbed": cfg.testbed, "seed": cfg.seed, "steps": cfg.steps, "batch": cfg.batch,
            "horizon": cfg.horizon, "target": cfg.target, "fed_actions": cfg.fed_actions,
            "env": asdict(cfg.env), "chunk": DATA_CHUNK}
    key = hashlib.sha256(json.dumps(what, sort_keys=True).encode()).hexdigest()[:16]
    return streams / f"{cfg.testbed}-s{cfg.seed}-{key}.npz"


def _kept_stream(cfg: TrainConfig, rng: np.random.Generator, sizes: list[int], streams: Path) -> list:
    """The chunks of `jepa_batch` for `sizes`, read from `stream_file` or simulated and kept there
    (written atomically: a reader never sees half a file; two writers write the same bytes)."""
    path = stream_file(cfg, streams)
    if path.exists():
        with np.load(path) as z:
            arrays = [z[f"a{i}"].astype(np.int64) for i in range(len(z.files))]
        cuts = np.cumsum([n * cfg.batch for n in sizes])[:-1]
        return [tuple(torch.from_numpy(np.ascontiguousarray(p)) for p in parts)
                for parts in zip(*(np.split(a, cuts) for a in arrays))]
    chunks = [jepa_batch(cfg, rng, n * cfg.batch) for n in sizes]
    arrays = [torch.cat(parts).numpy() for parts in zip(*chunks)]
    small = all(a.min() >= 0 and a.max() < 256 for a in arrays)  # tokens and action indices
    streams.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.stem}.{os.getpid()}.tmp.npz")
    np.savez(tmp, **{f"a{i}": a.astype(np.uint8) if small else a for i, a in enumerate(arrays)})
    os.replace(tmp, path)
    return chunks


def ema_update(model, tau: float):
    """ξ ← τξ + (1−τ)θ for every (online, target) pair of the model (one fused lerp)."""
    with torch.no_grad():
        targets, onlines = [], []
        for online, target in model.target_modules():
            targets += list(target.parameters())
            onlines += list(online.parameters())
        torch._foreach_lerp_(targets, onlines, 1 - tau)


def optimiser(cfg: TrainConfig, params) -> torch.optim.Adam:
    """Adam with the run's lr and (coupled, L2) weight decay over a model's trainable
    parameters (or a list of tensors); `fused` runs one kernel for all tensors. Every update
    is elementwise, so stacked ensemble members never interact through it."""
    params = params.parameters() if isinstance(params, torch.nn.Module) else params
    return torch.optim.Adam([p for p in params if p.requires_grad],
                            lr=cfg.lr, weight_decay=cfg.weight_decay, fused=True)


def progress(cfg: TrainConfig, quiet: bool, desc: str | None = None):
    """The progress bar of one run (or ensemble): a step count on stderr, off when quiet."""
    return tqdm(total=cfg.steps, desc=desc or f"{cfg.model}/{cfg.target}/{cfg.regulariser}/s{cfg.seed}",
                file=sys.stderr, disable=quiet or None, leave=False, mininterval=1.0)


def project_target_state(cfg: TrainConfig, z_hat, z_plus):
    """The target state the loss compares with: z⁺ itself, or (target_projection = orbit) its
    orbit projection onto ρ̂'s spectrum, under stop-gradient like the target itself."""
    if cfg.target_projection != "orbit":
        return z_plus
    from .density import orbit_projection

    with torch.no_grad():
        return orbit_projection(z_hat.detach(), z_plus)


def _update(cfg: TrainConfig, opt, loss: torch.Tensor, step: int, what: str) -> None:
    """Step 3's tail, shared by the JEPA and the supervised loop: refuse a NaN/inf loss, then
    backward, optional clipping, and one Adam step at the step's learning rate."""
    if not torch.isfinite(loss):
        raise TrainingDiverged(f"the loss became {loss.item()} ({what}); no record was written")
    opt.zero_grad(set_to_none=True)
    loss.backward()
    params = [p for g in opt.param_groups for p in g["params"]]
    if cfg.grad_clip:
        torch.nn.utils.clip_grad_norm_(params, cfg.grad_clip)
    if cfg.warmup:
        for g in opt.param_groups:
            g["lr"] = cfg.lr_at(step)
    opt.step()


def jepa_step(cfg: TrainConfig, model, opt, batch, step: int = 0) -> torch.Tensor:
    """One optimisation step of the paper's algorithm; returns the (detached) loss."""
    ctx_tok, ctx_act, fed, tgt_tok, tgt_act = batch
    # Step 0. the operator tables (K(o), the five U(a)) once per step, shared by all samples
    ops = model.step_operators()
    # Step 1. encode the context (online) and the target sequence (EMA, no gradient)
    if cfg.online_sees_future:
        ctx_tok, ctx_act = tgt_tok, tgt_act
    z_t = model.encode(ctx_tok, ctx_act, ops=ops)
    with torch.no_grad():
        z_plus = model.encode(tgt_tok, tgt_act, target=cfg.ema_tau > 0, ops=ops)
    # Step 2. predict k steps ahead: ρ̂_{t+k} = U(a_{t+k−1})⋯U(a_t) ρ_t (⋯)†
    z_hat = model.predict(z_t, fed, ops=ops)
    z_plus = project_target_state(cfg, z_hat, z_plus)
    # Step 3. JEPA loss ‖ĥ − sg[h⁺]‖² (+ regulariser), backward, step
    h_hat, h_plus = model.project_online(z_hat), model.project_target(z_plus)
    loss = jepa_loss(h_hat, h_plus, cfg.loss_norm)
    reg = REG_TERMS.get(cfg.regulariser)
    if reg is not None:
        loss = loss + cfg.reg_weight * reg(*reg_inputs(cfg.regulariser, model, z_t, z_hat,
                                                        z_plus, h_hat, h_plus, cfg.reg_on))
    _update(cfg, opt, loss, step, f"{cfg.model}, lr {cfg.lr}")
    # Step 4. move the target encoder: ξ ← τξ + (1−τ)θ (τ = 0 copies θ)
    ema_update(model, cfg.tau_at(step + 1))
    return loss.detach()


def train(cfg: TrainConfig, quiet: bool = False, streams: Path | None = None, device: str = "cpu"):
    """Train one model; returns (model, record). Raises TrainingDiverged on a NaN/inf loss.
    `streams`: where testbed training streams are kept (`batches`). `device`: where it trains
    (cpu | cuda); the model is built and seeded on the CPU, as everywhere, then moved, and the
    trained model is returned on the CPU."""
    provenance.set_determinism(cfg.seed, cfg.threads)
    rng = np.random.default_rng(cfg.seed)
    model = build_model(cfg).to(device)
    if cfg.model == "supervised":
        return _train_supervised(cfg, model, rng, quiet, device)
    opt = optimiser(cfg, model)
    curve, t0 = [], time.perf_counter()
    # ‖H1‖/‖H0‖ against the number of updates applied: 0 (the initialisation), then logged steps
    ratio_curve = [[0, model.action_ratio()]] if cfg.model == "uwm" else []
    with progress(cfg, quiet) as bar:
        for step, batch in enumerate(batches(cfg, rng, streams=streams)):
            batch = tuple(x.to(device) for x in batch)
            try:
                loss = jepa_step(cfg, model, opt, batch, step)
            except TrainingDiverged as e:
                raise TrainingDiverged(f"at step {step}, {e}") from None
            bar.update()
            # Step 5. log
            if step % cfg.log_every == 0 or step == cfg.steps - 1:
                curve.append([step, loss.item()])
                if cfg.model == "uwm":
                    ratio_curve.append([step + 1, model.action_ratio()])
    if not weights_finite(model):
        raise TrainingDiverged(f"the weights became NaN or infinite in the last update (step "
                               f"{cfg.steps - 1}); no record was written")
    model = model.cpu()
    record = run_record(cfg, model, curve, time.perf_counter() - t0, device)
    if cfg.model == "uwm":
        record["h1_h0_ratio"] = model.action_ratio()
        record["commutator_ratio"] = model.commutator_ratio()
        record["ratio_curve"] = ratio_curve
    return model, record


def supervised_batch(cfg: TrainConfig, rng, n: int | None = None, actions: str = "correct"):
    """Context tokens, then K masked steps with their actions, and the label 1[v_{t+K} > 0]."""
    from .env import indicator_set, perturbed_actions

    e, t, K = cfg.env, cfg.env.t_now, cfg.env.horizon
    ind = indicator_set(e, n or cfg.batch, rng)
    tok = ind.context.tokens.copy()
    tok[:, t + 1 :] = e.mask_token  # the future is never observed
    act = ind.context.actions[:, : t + K].copy()
    act[:, t:] = perturbed_actions(actions, act[:, t:], rng)
    return torch.from_numpy(tok), torch.from_numpy(act), torch.from_numpy(ind.labels).float()


def _train_supervised(cfg, model, rng, quiet, device="cpu"):
    opt = optimiser(cfg, model)
    curve, t0 = [], time.perf_counter()
    with progress(cfg, quiet) as bar:
        for step, batch in enumerate(batches(cfg, rng, supervised_batch)):
            tok, act, y = (x.to(device) for x in batch)
            loss = F.binary_cross_entropy_with_logits(model(tok, act), y)
            _update(cfg, opt, loss, step, f"supervised, step {step}")
            bar.update()
            if step % cfg.log_every == 0 or step == cfg.steps - 1:
                curve.append([step, loss.item()])
    if not weights_finite(model):
        raise TrainingDiverged("the supervised control's weights became NaN or infinite in the "
                               "last update; no record was written")
    return model.cpu(), run_record(cfg, model.cpu(), curve, time.perf_counter() - t0, device)


def weights_finite(model) -> bool:
    """Whether every floating tensor of the model's state is finite. The loss is checked before
    each update, so only the last update can leave non-finite weights unseen; such a model's
    record (its ratios, its latents) would hold NaN."""
    return all(bool(torch.isfinite(t).all()) for t in model.state_dict().values()
               if t.is_floating_point() or t.is_complex())


def run_record(cfg, model, curve, wall, device: str = "cpu"):
    """The JSON-able record of a trained run: its config, parameter counts, loss curve, wall
    time and the device it trained on, with provenance (the ensemble writes the same record
    for each member)."""
    return {"config": cfg.to_dict(), "seed": cfg.seed, "parameters": parameter_counts(model),
            "loss_curve": curve, "final_loss": curve[-1][1], "wall_time_s": wall,
            "device": str(device),
            "provenance": provenance.provenance(cfg.to_dict(), [cfg.seed], "run", wall,
                                                "uwm.train")}
