"""The benchmark's phase replica trains exactly like `train.jepa_step` (timings are never asserted)."""
import numpy as np
import pytest
import torch

from uwm import runs as R
from uwm import bench, provenance
from uwm import train as T


@pytest.mark.parametrize("model", ["uwm", "lstm"])
def test_phase_replica_equals_the_training_step(model):
    cfg = T.TrainConfig(model=model, lr=T.default_lr(model), steps=4)
    batches = [T.jepa_batch(cfg, np.random.default_rng(0)) for _ in range(4)]
    losses, states = [], []
    for step in (T.jepa_step, lambda c, m, o, b: bench.phase_step(c, m, o, b, {})):
        provenance.set_determinism(cfg.seed, 1)
        m = T.build_model(cfg)
        opt = T.optimiser(cfg, m)
        losses.append([float(step(cfg, m, opt, b)) for b in batches])
        states.append(m.state_dict())
    assert losses[0] == losses[1]
    assert all(torch.equal(states[0][k], states[1][k]) for k in states[0])


def test_phases_cover_the_step():
    prof = bench.phases(T.TrainConfig(model="lstm"), steps=2, warmup=1)
    assert list(prof) == list(bench.PHASES) and all(v >= 0 for v in prof.values())


def test_ensemble_bench_rows_feed_the_planner(monkeypatch):
    rows = bench.measure_ensembles(repeats=1, steps=2, sizes=(1, 2))
    assert {(r["model"], r["size"]) for r in rows} == {(m, n) for m in bench.ENSEMBLE_KINDS for n in (1, 2)}
    assert all(r["ms_per_run_step"] > 0 and len(r["samples"]) == 1 for r in rows)
    monkeypatch.setattr(R, "_bench_rows", lambda: rows)
    best = {m: min((r for r in rows if r["model"] == m), key=lambda r: r["ms_per_run_step"])["size"]
            for m in ("uwm", "lstm")}
    assert R.ensemble_size("uwm") == best["uwm"] and R.ensemble_size("gru") == best["lstm"]
    # the big vector runs' rows only report: a faster one never sets the vector models' size
    fast = [dict(r, ms_per_run_step=1e-6) if r["model"] == "lstm_h255" and r["size"] != best["lstm"] else r
            for r in rows]
    monkeypatch.setattr(R, "_bench_rows", lambda: fast)
    assert R.ensemble_size("lstm") == best["lstm"]
