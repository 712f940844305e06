"""`python -m uwm bench`: ms per training step, UWM-JEPA vs LSTM-JEPA, in one process.

Paper shapes (batch 8, context 15, k = 5, counterfactual target), one torch thread, the two
models interleaved so that machine noise hits both alike; median over repeats. Also ms per
30-step blind rollout of 64 states, and a per-phase profile of the step (operator tables,
encoders, predictor, loss, backward, Adam, EMA) that says where the time goes. Written to
`data/bench.json` with provenance; never a test assertion (timings are not facts about the code).
"""
from __future__ import annotations

import logging
import os
import statistics
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F

from . import ensemble, provenance
from .baselines import VectorConfig
from .train import (TrainConfig, build_model, ema_update, jepa_batch, jepa_loss, jepa_step, optimiser,
                    supervised_batch)


def _step_timer(cfg: TrainConfig, steps: int):
    """Times `train.jepa_step`, the exact step `train.train` runs, on pre-simulated batches."""
    provenance.set_determinism(cfg.seed, 1)
    model = build_model(cfg)
    opt = optimiser(cfg, model)
    rng = np.random.default_rng(0)
    batches = [jepa_batch(cfg, rng) for _ in range(steps)]  # data cost excluded

    def run() -> float:
        t0 = time.perf_counter()
        for batch in batches:
            jepa_step(cfg, model, opt, batch)
        return 1e3 * (time.perf_counter() - t0) / steps

    return model, run


PHASES = ("operators", "encode", "target", "predict", "loss", "backward", "adam", "ema")
"""The phases of `train.jepa_step`, in order (Step 0 … Step 4 of its comments)."""


def phase_step(cfg: TrainConfig, model, opt, batch, clock: dict) -> torch.Tensor:
    """`train.jepa_step` (ema_only regulariser) cut into `PHASES`, adding each phase's seconds
    to `clock`. A timing replica: `tests/test_bench.py` checks it trains exactly like the real step."""
    ctx_tok, ctx_act, fed, tgt_tok, tgt_act = batch
    t = time.perf_counter()

    def tick(name):
        nonlocal t
        now = time.perf_counter()
        clock[name] = clock.get(name, 0.0) + now - t
        t = now

    ops = model.step_operators(); tick("operators")
    z_t = model.encode(ctx_tok, ctx_act, ops=ops); tick("encode")
    with torch.no_grad():
        z_plus = model.encode(tgt_tok, tgt_act, target=True, ops=ops)
    tick("target")
    z_hat = model.predict(z_t, fed, ops=ops); tick("predict")
    loss = jepa_loss(model.project_online(z_hat), model.project_target(z_plus), cfg.loss_norm); tick("loss")
    opt.zero_grad(set_to_none=True)
    loss.backward(); tick("backward")
    opt.step(); tick("adam")
    ema_update(model, cfg.ema_tau); tick("ema")
    return loss.detach()


def phases(cfg: TrainConfig, steps: int, warmup: int = 10) -> dict:
    """Median-free phase profile: mean ms per phase over `steps` steps after `warmup`."""
    provenance.set_determinism(cfg.seed, 1)
    model = build_model(cfg)
    opt = optimiser(cfg, model)
    rng = np.random.default_rng(0)
    batches = [jepa_batch(cfg, rng) for _ in range(warmup + steps)]
    clock: dict = {}
    for i, batch in enumerate(batches):
        if i == warmup:
            clock.clear()
        phase_step(cfg, model, opt, batch, clock)
    return {k: 1e3 * clock[k] / steps for k in PHASES}


def _rollout_timer(model, n: int = 64, steps: int = 30):
    rho = torch.eye(16, dtype=torch.complex64).expand(n, 16, 16) / 16
    actions = torch.randint(0, 5, (n, steps), generator=torch.Generator().manual_seed(0))

    def run() -> float:
        t0 = time.perf_counter()
        with torch.no_grad():
            model.predict_steps(rho, actions)
        return 1e3 * (time.perf_counter() - t0)

    return run


ENSEMBLE_SIZES = (1, 4, 16, 64)
"""Ensemble sizes the bench measures; the planner (`runs.ensemble_size`) takes the cheapest."""


ENSEMBLE_KINDS = {
    "uwm": TrainConfig(model="uwm", lr=3e-4),
    "lstm": TrainConfig(model="lstm", lr=3e-4),
    "supervised_b64": TrainConfig(model="supervised", target="label", batch=64, lr=1e-3),
    "lstm_h255": TrainConfig(model="lstm", lr=3e-4, vector=VectorConfig(hidden=255)),
}
"""The runs the ensemble bench times: UWM-JEPA and LSTM-JEPA at the paper's shapes (the
planner's ensemble sizes come from these two), the supervised control at batch 64 and Table
S2's LSTM-JEPA at hidden 255 (the big vector runs)."""


def _ensemble_timer(cfg: TrainConfig, size: int, steps: int):
    """Times one ensemble step (the losses, backward, the members' Adam and EMA) of `size`
    members, on pre-simulated batches; returns ms per run-step (the step's time over `size`)."""
    provenance.set_determinism(cfg.seed, 1)
    cfgs = [replace(cfg, seed=s) for s in range(size)]
    stack = (ensemble.UWMStack if cfg.model == "uwm" else ensemble.VectorStack)(
        cfgs, [build_model(c) for c in cfgs])
    opt = ensemble.MemberAdam(stack.trainable())
    rngs = [np.random.default_rng(s) for s in range(size)]
    make = supervised_batch if cfg.model == "supervised" else jepa_batch
    losses_fn = ensemble.supervised_losses if cfg.model == "supervised" else ensemble.jepa_losses
    batches = [tuple(torch.stack(x) for x in zip(*[make(cfg, r) for r in rngs]))
               for _ in range(steps)]

    def run() -> float:
        t0 = time.perf_counter()
        for batch in batches:
            losses = losses_fn(cfg, stack, batch)
            opt.zero_grad(set_to_none=True)
            losses.sum().backward()
            opt.step([c.lr for c in cfgs], [c.weight_decay for c in cfgs])
            if stack.ema:
                stack.ema_update([1 - c.tau for c in cfgs])
        return 1e3 * (time.perf_counter() - t0) / steps / size

    return run


def measure_ensembles(repeats: int = 3, steps: int = 10, sizes=ENSEMBLE_SIZES, kinds=None) -> list[dict]:
    """ms per run-step for each of `ENSEMBLE_KINDS` at each ensemble size, all timers built
    first and then interleaved (repeat by repeat), median over repeats. Size 1 is the engine's
    ensemble of one; a kind the engine does not stack at all (`ensemble.compatible`) is timed
    at size 1 only, which is then its lone run's step."""
    torch.set_num_threads(1)
    kinds = kinds or ENSEMBLE_KINDS
    timers = {}
    for m in kinds:
        cfg = replace(ENSEMBLE_KINDS[m], steps=steps)
        short = max(2, steps // 2) if cfg.batch * cfg.vector.hidden > ensemble.VECTOR_MAX_WORK else steps
        for n in sizes if ensemble.compatible(cfg) else (1,):
            timers[(m, n)] = (_ensemble_timer(cfg, n, short) if ensemble.compatible(cfg)
                              else _lone_timer(cfg, short))
    for t in timers.values():
        t()  # warm-up
    samples = {k: [] for k in timers}
    for _ in range(repeats):
        for k, t in timers.items():
            samples[k].append(t())
    return [{"model": m, "size": n, "ms_per_run_step": statistics.median(samples[(m, n)]),
             "samples": samples[(m, n)]} for (m, n) in timers]


def _lone_timer(cfg: TrainConfig, steps: int):
    """ms per step of a run trained alone by `train.train`'s loop (JEPA or supervised)."""
    if cfg.model != "supervised":
        return _step_timer(cfg, steps)[1]
    provenance.set_determinism(cfg.seed, 1)
    model = build_model(cfg)
    opt = optimiser(cfg, model)
    rng = np.random.default_rng(0)
    batches = [supervised_batch(cfg, rng) for _ in range(steps)]

    def run() -> float:
        t0 = time.perf_counter()
        for tok, act, y in batches:
            opt.zero_grad(set_to_none=True)
            F.binary_cross_entropy_with_logits(model(tok, act), y).backward()
            opt.step()
        return 1e3 * (time.perf_counter() - t0) / steps

    return run


def measure(repeats: int = 5, steps: int = 40) -> dict:
    torch.set_num_threads(1)
    base = TrainConfig(steps=steps)
    uwm, t_uwm = _step_timer(replace(base, model="uwm"), steps)
    _, t_lstm = _step_timer(replace(base, model="lstm"), steps)
    t_roll = _rollout_timer(uwm)
    t_uwm(), t_lstm(), t_roll()  # warm-up
    samples = {"uwm_ms_per_step": [], "lstm_ms_per_step": [], "uwm_ms_per_rollout30": []}
    for _ in range(repeats):
        samples["uwm_ms_per_step"].append(t_uwm())
        samples["lstm_ms_per_step"].append(t_lstm())
        samples["uwm_ms_per_rollout30"].append(t_roll())
    med = {k: statistics.median(v) for k, v in samples.items()}
    med["ratio_uwm_over_lstm"] = med["uwm_ms_per_step"] / med["lstm_ms_per_step"]
    profile = {m: phases(replace(base, model=m), 4 * steps) for m in ("uwm", "lstm")}
    return {"median": med, "samples": samples, "phases_ms": profile,
            "ensemble": measure_ensembles(),
            "config": {"batch": base.batch, "context": base.env.context_len, "k": base.horizon,
                       "target": base.target, "steps_per_sample": steps, "repeats": repeats,
                       "threads": 1, "rollout_states": 64, "rollout_steps": 30,
                       "cpu_count": os.cpu_count()}}


def table(res: dict) -> str:
    m = res["median"]
    return ("| model | ms / training step | ratio to LSTM |\n|---|---|---|\n"
            f"| UWM-JEPA | {m['uwm_ms_per_step']:.2f} | {m['ratio_uwm_over_lstm']:.2f} |\n"
            f"| LSTM-JEPA | {m['lstm_ms_per_step']:.2f} | 1.00 |\n\n"
            f"30-step blind rollout of 64 states (UWM): {m['uwm_ms_per_rollout30']:.2f} ms"
            + ("\n\nms per phase of the step (mean, separate pass):\n\n| phase | UWM-JEPA | LSTM-JEPA |\n|---|---|---|\n"
               + "".join(f"| {k} | {res['phases_ms']['uwm'][k]:.2f} | {res['phases_ms']['lstm'][k]:.2f} |\n"
                         for k in PHASES) if "phases_ms" in res else "")
            + ("\n\nms per run-step in an ensemble (share of a lone run's step):\n\n"
               "| model | size | ms per run-step | share |\n|---|---|---|---|\n"
               + "".join(f"| {r['model']} | {r['size']} | {r['ms_per_run_step']:.2f} | "
                         f"{r['ms_per_run_step'] / _alone(res, r['model']):.2f} |\n"
                         for r in res["ensemble"]) if res.get("ensemble") else ""))


def _alone(res: dict, model: str) -> float:
    return next(r["ms_per_run_step"] for r in res["ensemble"] if r["model"] == model and r["size"] == 1)


def main(out_dir="data", repeats: int = 5) -> int:
    t0 = time.perf_counter()
    res = measure(repeats)
    res["provenance"] = provenance.provenance(res["config"], [], "bench", time.perf_counter() - t0,
                                              "python -m uwm bench")
    path = Path(out_dir) / "bench.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    provenance.atomic_write_json(path, res)
    print(table(res))
    logging.getLogger(__name__).info("wrote %s", path)
    return 0
