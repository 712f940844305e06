"""The ensemble engine: a member trains as it would alone, and independently of the others."""
from dataclasses import replace

import numpy as np
import pytest
import torch

from uwm import ensemble as E
from uwm import train as T

STEPS = 24
VECTOR_TOL = 1e-5
"""Largest |Δ| (relative for losses above 1) allowed between a vector-model member and the same run by `train.train` (loss
curve and every parameter): the engine's stacked LSTM/GRU cell and batched matmuls round
differently from `nn.LSTM`/`nn.GRU`; measured ≤ 1.2e-7 over 60 steps."""


def _cfg(model, **kw):
    target = "label" if model == "supervised" else kw.pop("target", "counterfactual")
    kw.setdefault("lr", T.default_lr(model))
    return T.TrainConfig(model=model, target=target, steps=kw.pop("steps", STEPS), log_every=4, **kw)


def _max_dev(a, b) -> float:
    (ma, ra), (mb, rb) = a, b
    ca, cb = np.array(ra["loss_curve"]), np.array(rb["loss_curve"])
    curve = (np.abs(ca - cb) / np.maximum(1.0, np.abs(cb))).max()  # relative above a loss of 1
    sa, sb = ma.state_dict(), mb.state_dict()
    return max(float(curve), *(float((sa[k] - sb[k]).abs().max()) for k in sa))


@pytest.mark.parametrize("model", ["uwm", "lstm", "gru", "mlp", "supervised"])
def test_member_equals_the_run_trained_alone(model):
    cfgs = [_cfg(model, seed=s) for s in (42, 7, 8, 9)]
    member = E.train_ensemble(cfgs)[0]
    alone = T.train(cfgs[0], quiet=True)
    dev = _max_dev(member, alone)
    if model == "uwm":  # the same operations as `UWMJEPA`, so the same bits
        assert dev == 0.0
    else:
        assert dev <= VECTOR_TOL
    assert member[1]["loss_curve"][0][0] == 0 and len(member[1]["loss_curve"]) == len(alone[1]["loss_curve"])


@pytest.mark.parametrize("model", ["uwm", "lstm", "supervised"])
def test_member_does_not_depend_on_the_others(model):
    a = E.train_ensemble([_cfg(model, seed=s) for s in (42, 7, 8)])[0]
    b = E.train_ensemble([_cfg(model, seed=s) for s in (42, 99, 8)])[0]
    c = E.train_ensemble([_cfg(model, seed=42)])[0]  # an ensemble of one
    assert _max_dev(a, b) == 0.0  # who else is in the ensemble: bit for bit
    # its size: UWM bit for bit; the vector models' batched matmuls take another kernel at
    # S = 1, so a resumed `make data` that regroups runs may differ from a fresh one by rounding
    assert _max_dev(a, c) == 0.0 if model == "uwm" else _max_dev(a, c) <= VECTOR_TOL


@pytest.mark.parametrize("target,reg", [("teacher", "ema_vicreg"), ("teacher", "ema_barlow"),
                                        ("teacher", "ema_logdet"), ("teacher", "contrastive"),
                                        ("teacher", "none"), ("passive", "ema_only")])
def test_regularisers_use_each_members_own_batch(target, reg):
    cfgs = [_cfg("uwm", target=target, regulariser=reg, seed=s, steps=6) for s in (42, 7)]
    member = E.train_ensemble(cfgs)[0]
    alone = T.train(cfgs[0], quiet=True)
    assert _max_dev(member, alone) <= 1e-5


def _uwm_with(**kw):
    from uwm.model import UWMConfig

    return {"uwm": UWMConfig(**kw)}


def _vector_with(**kw):
    from uwm.baselines import VectorConfig

    return {"vector": VectorConfig(**kw)}


@pytest.mark.parametrize("model,kw", [
    ("uwm", _uwm_with(filter_tying="h0")), ("uwm", _uwm_with(filter_tying="unitary")),
    ("uwm", {"warmup": 10, "tau_schedule": "cosine", "grad_clip": 0.5}),
    ("uwm", {"target_projection": "orbit"}),
    ("lstm", _vector_with(head_norm="layernorm", head_act="relu")),
    ("lstm", {"warmup": 10, "tau_schedule": "cosine", "grad_clip": 0.05, "loss_norm": "l2"}),
    ("lstm", {"regulariser": "ema_vicreg", "reg_on": "projection"}),
    ("gru", {"regulariser": "ema_barlow", "reg_on": "latent"})])
def test_protocol_axes_train_alike_in_the_engine(model, kw):
    """Filter tying, the vector protocol's tuning axes, and the schedules: a member is the run
    trained alone (clipping uses each member's own gradient norm)."""
    cfgs = [_cfg(model, seed=s, **kw) for s in (42, 7)]
    member = E.train_ensemble(cfgs)[0]
    alone = T.train(cfgs[0], quiet=True)
    assert _max_dev(member, alone) <= (0.0 if model == "uwm" and "grad_clip" not in kw else VECTOR_TOL)


def test_a_diverging_member_is_dropped_and_the_others_go_on(monkeypatch, caplog):
    real = T.build_model

    def poisoned(cfg):
        m = real(cfg)
        if cfg.seed == 7:  # this member's loss is NaN from the first step
            with torch.no_grad():
                m.encoder.core.weight_hh_l0.fill_(float("nan"))
        return m

    monkeypatch.setattr(T, "build_model", poisoned)
    cfgs = [_cfg("lstm", seed=s) for s in (42, 7, 8)]
    out = E.train_ensemble(cfgs)
    assert out[1] is None and "seed 7 diverged" in caplog.text
    monkeypatch.setattr(T, "build_model", real)
    for i in (0, 2):
        assert _max_dev(out[i], T.train(cfgs[i], quiet=True)) <= VECTOR_TOL


@pytest.mark.parametrize("kind", ["lstm", "gru"])
def test_stacked_cells_match_torch(kind):
    torch.manual_seed(0)
    mods = [(torch.nn.LSTM if kind == "lstm" else torch.nn.GRU)(5, 7, batch_first=True) for _ in range(3)]
    P = {f"c.{n}": torch.stack([dict(m.named_parameters())[n] for m in mods])
         for n, _ in mods[0].named_parameters()}
    x = torch.randn(3, 4, 6, 5)
    got = (E.lstm if kind == "lstm" else E.gru)(P, "c", x)
    for i, m in enumerate(mods):
        h = m(x[i])[1]
        h = h[0] if kind == "lstm" else h
        torch.testing.assert_close(got[i], h[0], rtol=0, atol=1e-6)


def test_plan_groups_runs_equal_up_to_the_seed(monkeypatch):
    monkeypatch.setattr(T, "_bench_rows", lambda: [
        {"model": "uwm", "size": 1, "ms_per_run_step": 5.0},
        {"model": "uwm", "size": 4, "ms_per_run_step": 3.0},
        {"model": "uwm", "size": 16, "ms_per_run_step": 3.5},
        {"model": "lstm", "size": 1, "ms_per_run_step": 4.0},
        {"model": "lstm", "size": 64, "ms_per_run_step": 0.3}])
    uwm = [_cfg("uwm", seed=s) for s in range(10)]
    lstm = [_cfg("lstm", seed=s) for s in range(5)]
    ortho = [_cfg("ortho", target="teacher", seed=s) for s in range(2)]
    tasks = T.plan(uwm + lstm + ortho)
    sizes = sorted(len(t) for t in tasks)
    assert sizes == [1, 1, 3, 3, 4, 5]  # UWM: size 4 measured best, 10 runs split evenly
    for t in tasks:
        assert len({E.group_key(c) for c in t}) == 1
    assert sorted(c.seed for t in tasks for c in t if c.model == "uwm") == list(range(10))


def test_task_passes_over_runs_another_process_trains(tmp_path):
    cfgs = [_cfg("lstm", seed=s, steps=4) for s in (1, 2)]
    with T._lock(cfgs[0], tmp_path):  # held elsewhere
        done = T._train_task(cfgs, tmp_path)
    assert [k for k, _ in done] == [T.run_key(cfgs[1])]
    assert T.is_cached(cfgs[1], tmp_path) and not T.is_cached(cfgs[0], tmp_path)


def test_incompatible_configs_are_refused():
    with pytest.raises(ValueError, match="differ only in their seed"):
        E.train_ensemble([_cfg("uwm", seed=1), _cfg("uwm", seed=2, lr=1e-3)])
    assert not E.compatible(_cfg("ortho", target="teacher"))
    assert not E.compatible(replace(_cfg("uwm"), uwm=replace(_cfg("uwm").uwm, head="mlp")))
