"""The ensemble engine: a member trains as it would alone, and independently of the others.

What is exact and what is within rounding (docs/protocol.md §12): a member never depends on
who else is in its ensemble, bit for bit on any machine (each kernel computes a batch entry
from that entry alone). It equals the run trained alone by `train.train` within the training
tolerance of `tests/tolerances.py` (the stacked kernels may sum in another order than the lone
ones); bit for bit for UWM-JEPA without a batch-statistics regulariser on the code paths where
the stacked and the lone kernels coincide, which `tests/test_cpu_paths.py` checks on the
portable path (`MKL_CBWR=COMPATIBLE`, `ATEN_CPU_CAPABILITY=default`, the same on every x86-64
CPU). A member reading another member's batch exceeds the tolerance by orders of magnitude
(`test_a_member_reading_another_batch_is_caught`)."""
from dataclasses import replace

import numpy as np
import pytest
import torch

import tolerances as tol
from uwm import runs as R
from uwm import ensemble as E
from uwm import provenance
from uwm import train as T

STEPS = 24
"""Steps of the equivalence runs: long enough for Adam's moments to matter, short enough for the
first-order training tolerance (`tolerances.FIRST_ORDER_STEPS` bounds the ill-conditioned runs,
which use 6)."""


def _cfg(model, **kw):
    target = "label" if model == "supervised" else kw.pop("target", "counterfactual")
    kw.setdefault("lr", T.default_lr(model))
    return T.TrainConfig(model=model, target=target, steps=kw.pop("steps", STEPS), log_every=4, **kw)


def _tol(cfg) -> tuple[float, float]:
    """(parameter, loss) tolerance of `cfg` (`tolerances.for_run`, on its freshly built model)."""
    provenance.set_determinism(cfg.seed, cfg.threads)
    return tol.for_run(cfg, T.build_model(cfg))


def _devs(a, b) -> tuple[float, float]:
    """(largest |Δθ| over every parameter, largest loss-curve deviation, relative above a loss
    of 1) between two trained (model, record) pairs."""
    (ma, ra), (mb, rb) = a, b
    ca, cb = np.array(ra["loss_curve"]), np.array(rb["loss_curve"])
    curve = float((np.abs(ca - cb) / np.maximum(1.0, np.abs(cb))).max())
    sa, sb = ma.state_dict(), mb.state_dict()
    return max(float((sa[k] - sb[k]).abs().max()) for k in sa), curve


def _max_dev(a, b) -> float:
    return max(_devs(a, b))


def _within(a, b, cfg) -> None:
    (dp, dl), (tp, tl) = _devs(a, b), _tol(cfg)
    assert dp <= tp, f"parameters deviate by {dp:.3g}, tolerance {tp:.3g}"
    assert dl <= tl, f"loss curve deviates by {dl:.3g}, tolerance {tl:.3g}"


@pytest.mark.parametrize("model", ["uwm", "lstm", "gru", "ortho", "mlp", "supervised"])
def test_member_equals_the_run_trained_alone(model):
    cfgs = [_cfg(model, seed=s) for s in (42, 7, 8, 9)]
    member = E.train_ensemble(cfgs)[0]
    alone = T.train(cfgs[0], quiet=True)
    _within(member, alone, cfgs[0])  # bit for bit for UWM on the portable path: test_cpu_paths
    assert member[1]["loss_curve"][0][0] == 0 and len(member[1]["loss_curve"]) == len(alone[1]["loss_curve"])


@pytest.mark.parametrize("model", ["uwm", "lstm", "ortho", "supervised"])
def test_member_does_not_depend_on_the_others(model):
    a = E.train_ensemble([_cfg(model, seed=s) for s in (42, 7, 8)])[0]
    b = E.train_ensemble([_cfg(model, seed=s) for s in (42, 99, 8)])[0]
    c = E.train_ensemble([_cfg(model, seed=42)])[0]  # an ensemble of one
    assert _max_dev(a, b) == 0.0  # who else is in the ensemble: bit for bit, on any machine
    # its size: a batched matmul may take another kernel at S = 1 (the vector models' do here),
    # so a resumed `make data` that regroups runs may differ from a fresh one by rounding
    _within(a, c, _cfg(model, seed=42))


@pytest.mark.parametrize("target,reg", [("teacher", "ema_vicreg"), ("teacher", "ema_barlow"),
                                        ("teacher", "ema_logdet"), ("teacher", "contrastive"),
                                        ("teacher", "none"), ("passive", "ema_only")])
def test_regularisers_use_each_members_own_batch(target, reg):
    """The batch statistics (VICReg's variance, the covariances of Barlow and log-det) are each
    member's own. Not bit for bit: their covariance is a batched matmul whose backward sums in
    another order than the lone run's (here and on every emulated code path), and log-det's
    gradient C⁻¹ amplifies that by κ(C) (`tolerances.logdet_condition`): on an AMD EPYC this
    test once failed against a fixed 1e-5, at 2.46e-5, rounding, not a bug."""
    cfgs = [_cfg("uwm", target=target, regulariser=reg, seed=s, steps=6) for s in (42, 7)]
    member = E.train_ensemble(cfgs)[0]
    alone = T.train(cfgs[0], quiet=True)
    _within(member, alone, cfgs[0])


def _reading_the_next_members_batch(real):
    def stacked(cfgs, rngs, streams=None):
        for parts in real(cfgs, rngs, streams):
            yield tuple(parts[(i + 1) % len(parts)] for i in range(len(parts)))
    return stacked


@pytest.mark.parametrize("kw,margin", [({}, 1000.0), ({"target": "teacher", "regulariser": "ema_logdet"}, 100.0)])
def test_a_member_reading_another_batch_is_caught(monkeypatch, kw, margin):
    """The tolerance is not a loosening: a member trained on its neighbour's batches (its own
    seed, init and optimiser) deviates from its lone run by `margin` × the tolerance or more,
    for the best-conditioned run and for the worst (log-det, κ(C) ≈ 7e3: its separation is
    what the conditioning allows, 1/(G·κ·eps))."""
    cfgs = [_cfg("uwm", seed=s, steps=6, **kw) for s in (42, 7)]
    alone = T.train(cfgs[0], quiet=True)
    monkeypatch.setattr(E, "_stacked_batches", _reading_the_next_members_batch(E._stacked_batches))
    wrong = E.train_ensemble(cfgs)[0]
    (dp, _), (tp, _) = _devs(wrong, alone), _tol(cfgs[0])
    assert dp > margin * tp, (dp, tp)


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
    ("gru", {"regulariser": "ema_barlow", "reg_on": "latent"}),
    ("lstm", _vector_with(predictor="lie")), ("lstm", _vector_with(predictor="ssm")),
    ("lstm", _vector_with(predictor="ode")), ("lstm", _vector_with(predictor="transformer")),
    ("gru", _vector_with(predictor="residual", head_norm="layernorm"))])
def test_protocol_axes_train_alike_in_the_engine(model, kw):
    """Filter tying, the vector protocol's tuning axes, the schedules, and every vector
    predictor (notebook 08's Lie, diagonal-SSM, neural-ODE and Transformer predictors): a member
    is the run trained alone (clipping uses each member's own gradient norm)."""
    cfgs = [_cfg(model, seed=s, **kw) for s in (42, 7)]
    member = E.train_ensemble(cfgs)[0]
    alone = T.train(cfgs[0], quiet=True)
    _within(member, alone, cfgs[0])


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
        _within(out[i], T.train(cfgs[i], quiet=True), cfgs[i])


@pytest.mark.parametrize("kind", ["lstm", "gru"])
def test_stacked_cells_match_torch(kind):
    torch.manual_seed(0)
    mods = [(torch.nn.LSTM if kind == "lstm" else torch.nn.GRU)(5, 7, batch_first=True) for _ in range(3)]
    P = {f"c.{n}": torch.stack([dict(m.named_parameters())[n] for m in mods])
         for n, _ in mods[0].named_parameters()}
    x = torch.randn(3, 4, 6, 5)
    got = (E.lstm if kind == "lstm" else E.gru)(P, "c", x)
    # the final h after 6 steps, each a gate sum over input 5 + hidden 7 (|h| ≤ 1, weights
    # ≤ 1/√7): 6 chained sums of 12 terms; a wrong gate order errs by O(0.1)
    atol = tol.rounding(torch.float32, n=6 * 12)
    for i, m in enumerate(mods):
        h = m(x[i])[1]
        h = h[0] if kind == "lstm" else h
        torch.testing.assert_close(got[i], h[0], rtol=0, atol=atol)


def test_plan_groups_runs_equal_up_to_the_seed(monkeypatch):
    monkeypatch.setattr(R, "_bench_rows", lambda: [
        {"model": "uwm", "size": 1, "ms_per_run_step": 5.0},
        {"model": "uwm", "size": 4, "ms_per_run_step": 3.0},
        {"model": "uwm", "size": 16, "ms_per_run_step": 3.5},
        {"model": "lstm", "size": 1, "ms_per_run_step": 4.0},
        {"model": "lstm", "size": 64, "ms_per_run_step": 0.3}])
    uwm = [_cfg("uwm", seed=s) for s in range(10)]
    lstm = [_cfg("lstm", seed=s) for s in range(5)]
    ortho = [_cfg("ortho", target="teacher", seed=s) for s in range(2)]
    head = [replace(_cfg("uwm", seed=s), uwm=replace(_cfg("uwm").uwm, head="mlp")) for s in range(2)]
    tasks = R.plan(uwm + lstm + ortho + head)
    sizes = sorted(len(t) for t in tasks)
    assert sizes == [1, 1, 2, 3, 3, 4, 5]  # UWM: size 4 measured best, 10 runs split evenly; g_φ alone
    for t in tasks:
        assert len({E.group_key(c) for c in t}) == 1
    assert sorted(c.seed for t in tasks for c in t if c.model == "uwm" and c.uwm.head == "none") == list(range(10))


def test_task_passes_over_runs_another_process_trains(tmp_path):
    cfgs = [_cfg("lstm", seed=s, steps=4) for s in (1, 2)]
    with R.lock(cfgs[0], tmp_path):  # held elsewhere
        done = R.train_task(cfgs, tmp_path)
    assert [k for k, _ in done] == [R.run_key(cfgs[1])]
    assert R.is_cached(cfgs[1], tmp_path) and not R.is_cached(cfgs[0], tmp_path)


def test_incompatible_configs_are_refused():
    with pytest.raises(ValueError, match="differ only in their seed and member settings"):
        E.train_ensemble([_cfg("uwm", seed=1), _cfg("uwm", seed=2, regulariser="ema_vicreg")])
    with pytest.raises(ValueError, match="differ only in their seed and member settings"):
        E.train_ensemble([_cfg("uwm", seed=1), _cfg("uwm", seed=2, tau=0.0)])  # no EMA target at all
    with pytest.raises(ValueError, match="distinct configs"):
        E.train_ensemble([_cfg("uwm", seed=1), _cfg("uwm", seed=1)])
    big = _cfg("supervised", batch=64)
    assert not E.compatible(replace(big, vector=replace(big.vector, hidden=255)))
    assert not E.compatible(replace(_cfg("uwm"), uwm=replace(_cfg("uwm").uwm, head="mlp")))


@pytest.mark.parametrize("testbed,model", [("ring", "uwm"), ("cartpole_reject", "lstm"), ("pendulum", "gru")])
def test_a_member_on_a_testbed_is_the_run_trained_alone(testbed, model):
    """On a testbed the engine reads the testbed's alphabet (UWM-JEPA's action values, the vector
    encoders' padding action) from its template: a member is still the lone run."""
    cfgs = [_cfg(model, seed=s, testbed=testbed, target="teacher", steps=8) for s in (42, 7)]
    member = E.train_ensemble(cfgs)[0]
    alone = T.train(cfgs[0], quiet=True)
    _within(member, alone, cfgs[0])


# -- ensembles over settings ---------------------------------------------------------------
def _settings(model):
    """Three members that differ in every member setting the model has, and in the data."""
    from uwm.env import EnvConfig

    if model == "supervised":
        return [_cfg(model, seed=42),
                _cfg(model, seed=7, lr=3e-3, weight_decay=1e-3, warmup=6, env=EnvConfig(process_noise=0.05)),
                _cfg(model, seed=42, lr=5e-4, weight_decay=0.0, grad_clip=0.05)]
    reg = {"regulariser": "ema_vicreg"}  # so that the regulariser's weight matters
    return [_cfg(model, seed=42, **reg),
            _cfg(model, seed=7, lr=1e-3 if model == "uwm" else 3e-3, weight_decay=1e-3, tau=0.9, tau_schedule="cosine",
                 reg_weight=0.5, env=EnvConfig(obs_phase=2), **reg),
            _cfg(model, seed=42, warmup=6, tau=0.999, reg_weight=0.02, grad_clip=0.05, **reg)]


@pytest.mark.parametrize("model", ["uwm", "lstm", "gru", "ortho", "mlp", "supervised"])
def test_members_with_their_own_settings_are_their_lone_runs(model):
    """Members that differ in learning rate, warm-up, weight decay, τ and its schedule, the
    regulariser's weight, clipping and the observation phase (two of them even share a seed)
    each equal their own lone run, within the same tolerance as a seed ensemble's members."""
    cfgs = _settings(model)
    out = E.train_ensemble(cfgs)
    assert out[0][1]["ensemble"]["member_settings"]
    for cfg, member in zip(cfgs, out):
        _within(member, T.train(cfg, quiet=True), cfg)


@pytest.mark.parametrize("model", ["uwm", "lstm", "supervised"])
def test_a_member_does_not_depend_on_the_others_settings(model):
    """Bit for bit: the same member beside others of other learning rates, decays, τ, weights
    and clipping (each kernel call covers the rows of one setting; every operation is
    elementwise or per member)."""
    first, *others = _settings(model)
    a = E.train_ensemble([first, others[0]])[0]
    b = E.train_ensemble([first, others[1]])[0]
    assert _max_dev(a, b) == 0.0


def test_a_member_given_another_members_settings_is_caught():
    """The settings tests can fail: a member updated with its neighbour's learning rate is far
    outside the tolerance of its lone run."""
    cfgs = _settings("uwm")[:2]
    real = E.MemberAdam.step

    def swapped(self, lr, weight_decay):
        return real(self, lr[::-1], weight_decay)

    alone = T.train(cfgs[0], quiet=True)
    E.MemberAdam.step = swapped
    try:
        wrong = E.train_ensemble(cfgs)[0]
    finally:
        E.MemberAdam.step = real
    (dp, _), (tp, _) = _devs(wrong, alone), _tol(cfgs[0])
    assert dp > 100 * tp, (dp, tp)


def test_plan_groups_runs_that_differ_in_member_settings(monkeypatch):
    from uwm.env import EnvConfig

    monkeypatch.setattr(R, "_bench_rows", lambda: [
        {"model": "uwm", "size": 1, "ms_per_run_step": 5.0},
        {"model": "uwm", "size": 16, "ms_per_run_step": 2.0}])
    cfgs = [_cfg("uwm", seed=s, lr=lr, env=EnvConfig(obs_phase=ph))
            for s in (1, 2) for lr in (1e-3, 3e-3) for ph in (0, 1)]
    cfgs.append(_cfg("uwm", seed=1, regulariser="ema_vicreg"))  # another regulariser form
    tasks = R.plan(cfgs)
    assert sorted(len(t) for t in tasks) == [1, 8]


# -- the device flag ------------------------------------------------------------------------------
def test_a_run_records_its_device_and_loads_on_the_cpu(tmp_path):
    cfgs = [_cfg("uwm", seed=s, steps=4) for s in (42, 7)]
    member = E.train_ensemble(cfgs)[0]
    model, record = T.train(cfgs[0], quiet=True)
    assert member[1]["device"] == record["device"] == "cpu"
    R.save_run(model, record, tmp_path / "run")
    loaded, _ = R.load_run(tmp_path / "run")
    assert all(t.device.type == "cpu" for t in loaded.state_dict().values())


@pytest.mark.skipif(not torch.cuda.is_available(), reason="no CUDA device on this machine")
@pytest.mark.parametrize("model", ["uwm", "lstm", "gru", "mlp", "supervised", "ortho"])
def test_a_run_on_cuda_is_its_cpu_run(model, tmp_path):
    """On a GPU: a lone run and an ensemble member trained on CUDA equal the CPU's lone run
    within the training tolerance (another device rounds differently), record their device, and
    load back on the CPU."""
    target = {"ortho": "teacher"}.get(model, "counterfactual")
    cfgs = [_cfg(model, seed=s, **({} if model == "supervised" else {"target": target})) for s in (42, 7)]
    cpu = T.train(cfgs[0], quiet=True)
    gpu = T.train(cfgs[0], quiet=True, device="cuda")
    assert gpu[1]["device"] == "cuda"
    _within(gpu, cpu, cfgs[0])
    if E.compatible(cfgs[0]):
        member = E.train_ensemble(cfgs, device="cuda")[0]
        _within(member, cpu, cfgs[0])
    R.save_run(*gpu, tmp_path / "run")
    _within(R.load_run(tmp_path / "run"), cpu, cfgs[0])


@pytest.mark.parametrize("predictor", ["lie", "ssm", "ode", "transformer"])
def test_a_stacked_predictor_does_not_depend_on_the_others(predictor):
    kw = _vector_with(predictor=predictor)
    a = E.train_ensemble([_cfg("lstm", seed=s, steps=6, **kw) for s in (42, 7)])[0]
    b = E.train_ensemble([_cfg("lstm", seed=s, steps=6, **kw) for s in (42, 99)])[0]
    assert _max_dev(a, b) == 0.0


@pytest.mark.parametrize("model,hidden,batch", [("lstm", 255, 8), ("supervised", 63, 64), ("lstm", 63, 8)])
def test_a_big_lstm_member_is_its_lone_run(model, hidden, batch):
    """Table S2's hidden 255 and the supervised control's hidden 63 at batch 64 run their
    recurrence through torch's fused LSTM kernel member by member; hidden 63 at batch 8 through
    the stacked cell. Each member is its lone run within the tolerance."""
    cfg = _cfg(model, batch=batch, steps=8)
    cfgs = [replace(cfg, seed=s, vector=replace(cfg.vector, hidden=hidden)) for s in (42, 7)]
    assert E.compatible(cfgs[0])
    out = E.train_ensemble(cfgs)
    for c, member in zip(cfgs, out):
        _within(member, T.train(c, quiet=True), c)
