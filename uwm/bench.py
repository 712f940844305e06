"""`python -m uwm bench`: ms per training step, UWM-JEPA vs LSTM-JEPA, in one process.

Paper shapes (batch 8, context 15, k = 5, counterfactual target), one torch thread, the two
models interleaved so that machine noise hits both alike; median over repeats. Also ms per
30-step blind rollout of 64 states. Written to `data/bench.json` with provenance; never a
test assertion (timings are not facts about the code).
"""
from __future__ import annotations

import statistics
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import torch

from . import provenance
from .train import TrainConfig, build_model, jepa_batch, jepa_step, optimiser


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


def _rollout_timer(model, n: int = 64, steps: int = 30):
    rho = torch.eye(16, dtype=torch.complex64).expand(n, 16, 16) / 16
    actions = torch.randint(0, 5, (n, steps), generator=torch.Generator().manual_seed(0))

    def run() -> float:
        t0 = time.perf_counter()
        with torch.no_grad():
            model.predict_steps(rho, actions)
        return 1e3 * (time.perf_counter() - t0)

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
    return {"median": med, "samples": samples,
            "config": {"batch": base.batch, "context": base.env.context_len, "k": base.horizon,
                       "target": base.target, "steps_per_sample": steps, "repeats": repeats,
                       "threads": 1, "rollout_states": 64, "rollout_steps": 30}}


def table(res: dict) -> str:
    m = res["median"]
    return ("| model | ms / training step | ratio to LSTM |\n|---|---|---|\n"
            f"| UWM-JEPA | {m['uwm_ms_per_step']:.2f} | {m['ratio_uwm_over_lstm']:.2f} |\n"
            f"| LSTM-JEPA | {m['lstm_ms_per_step']:.2f} | 1.00 |\n\n"
            f"30-step blind rollout of 64 states (UWM): {m['uwm_ms_per_rollout30']:.2f} ms")


def main(out_dir="data", repeats: int = 5) -> int:
    t0 = time.perf_counter()
    res = measure(repeats)
    res["provenance"] = provenance.provenance(res["config"], [], "bench", time.perf_counter() - t0,
                                              "python -m uwm bench")
    path = Path(out_dir) / "bench.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    provenance.atomic_write_json(path, res)
    print(table(res))
    print(f"wrote {path}")
    return 0
