"""The training loop: determinism, records, checkpoints, the run cache, divergence.

Determinism is bit for bit here: the same seed on one machine and CPU code path, with any
number of jobs (docs/protocol.md §12 (b)); across code paths it is within the tolerances of
`tests/tolerances.py`, which `tests/test_cpu_paths.py` checks."""
import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import torch

from uwm import runs as R
from uwm import train as T


def _cfg(**kw):
    return T.TrainConfig(steps=kw.pop("steps", 12), log_every=4, **kw)


@pytest.mark.parametrize("model", ["uwm", "lstm"])
def test_same_seed_same_loss_curve(model):
    a = T.train(_cfg(model=model, seed=3), quiet=True)[1]["loss_curve"]
    b = T.train(_cfg(model=model, seed=3), quiet=True)[1]["loss_curve"]
    c = T.train(_cfg(model=model, seed=4), quiet=True)[1]["loss_curve"]
    assert a == b and a != c


@pytest.mark.parametrize("target", ["teacher", "counterfactual", "passive"])
@pytest.mark.parametrize("reg", T.REGULARISERS)
def test_every_target_and_regulariser_trains(target, reg):
    _, rec = T.train(_cfg(model="uwm", target=target, regulariser=reg, steps=3), quiet=True)
    assert all(math.isfinite(l) for _, l in rec["loss_curve"])


def test_record_has_provenance_and_ratio():
    _, rec = T.train(_cfg(model="uwm"), quiet=True)
    for key in ("config", "seed", "parameters", "loss_curve", "wall_time_s", "provenance",
                "h1_h0_ratio", "ratio_curve", "commutator_ratio"):
        assert key in rec
    for key in ("git_commit", "versions", "torch_threads", "package_version"):
        assert key in rec["provenance"]


def test_checkpoint_roundtrip_is_weights_only(tmp_path):
    model, rec = T.train(_cfg(model="uwm"), quiet=True)
    R.save_run(model, rec, tmp_path)
    torch.load(tmp_path / "model.pt", weights_only=True)  # no pickled code inside
    loaded, rec2 = R.load_run(tmp_path)
    assert rec2["loss_curve"] == rec["loss_curve"]
    for (k, v), (k2, v2) in zip(model.state_dict().items(), loaded.state_dict().items()):
        assert k == k2 and torch.equal(v, v2)


@pytest.mark.parametrize("model", ["lstm", "ortho"])  # the ensemble engine's path, and train's
def test_run_cache_trains_once(tmp_path, monkeypatch, model):
    from uwm import ensemble

    calls = []
    real, real_ens = T.train, ensemble.train_ensemble
    monkeypatch.setattr(T, "train", lambda cfg, quiet=True, streams=None, device="cpu": calls.append(cfg) or real(cfg, quiet, streams, device))
    monkeypatch.setattr(ensemble, "train_ensemble",
                        lambda cfgs, quiet=True, streams=None, device="cpu": calls.extend(cfgs) or real_ens(cfgs, quiet, streams, device))
    cfg = _cfg(model=model)
    R.get_or_train(cfg, tmp_path)
    R.get_or_train(cfg, tmp_path)
    assert len(calls) == 1
    assert R.run_key(cfg) != R.run_key(replace(cfg, seed=cfg.seed + 1))


def test_code_version_ignores_documentation_but_not_code(tmp_path):
    import shutil

    src = Path(T.__file__).parent
    for name in R.HASHED:
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(src / name, tmp_path / name)
    assert R.code_version(tmp_path) == R.code_version()
    ring = tmp_path / "testbeds" / "ring.py"  # a testbed decides what a run trains on
    ring.write_text(ring.read_text(encoding="utf-8").replace("slip: float = 0.1", "slip: float = 0.2"), encoding="utf-8")
    assert R.code_version(tmp_path) != R.code_version()
    shutil.copy(src / "testbeds" / "ring.py", ring)
    model = tmp_path / "model.py"
    text = model.read_text(encoding="utf-8")
    doc = '"""UWM-JEPA: a density-matrix latent'
    assert doc in text and "\n\nclass " in text
    edited = text.replace(doc, '"""A reworded docstring.\n\n' + doc[3:], 1)
    edited = edited.replace("\n\nclass ", "\n\n# a new comment\n\n\nclass ", 1)
    model.write_text(edited, encoding="utf-8")
    assert R.code_version(tmp_path) == R.code_version()  # documentation, comments, blank lines
    model.write_text(text.replace("0.5", "0.50001", 1), encoding="utf-8")
    assert "0.5" in text and R.code_version(tmp_path) != R.code_version()  # one constant
    model.write_text(text.replace("\n\nclass ", "\n\nx = 1\n\n\nclass ", 1), encoding="utf-8")
    assert R.code_version(tmp_path) != R.code_version()  # one statement


def test_parallel_runs_equal_serial(tmp_path):
    cfgs = [_cfg(model="lstm", seed=s, steps=6) for s in (1, 2)]
    serial = [r["loss_curve"] for _, r in R.train_many(cfgs, jobs=1, cache=tmp_path / "a")]
    parallel = [r["loss_curve"] for _, r in R.train_many(cfgs, jobs=2, cache=tmp_path / "b")]
    assert serial == parallel


@pytest.mark.parametrize("kw,msg", [({"model": "gpt"}, "unknown model"),
                                    ({"target": "future"}, "unknown target"),
                                    ({"regulariser": "dropout"}, "unknown regulariser"),
                                    ({"steps": 0}, "steps must be positive"),
                                    ({"batch": 0}, "batch must be")])
def test_bad_config_is_rejected(kw, msg):
    with pytest.raises(ValueError, match=msg):
        T.TrainConfig(**kw)


def test_divergence_stops_without_record(tmp_path):
    with pytest.raises(T.TrainingDiverged, match="no record"):
        T.train(_cfg(model="lstm", lr=1e30, steps=30), quiet=True)


def test_dask_cluster_runs_equal_serial(tmp_path):
    """The same run list on a Dask cluster (joblib's Dask backend) gives the same records."""
    distributed = pytest.importorskip("dask.distributed")
    cfgs = [_cfg(model="lstm", seed=s, steps=6) for s in (5, 6)]
    serial = [r["loss_curve"] for _, r in R.train_many(cfgs, jobs=1, cache=tmp_path / "a")]
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster:
        remote = R.train_many(cfgs, cache=tmp_path / "b", scheduler=cluster.scheduler_address)
    assert serial == [r["loss_curve"] for _, r in remote]


def test_ratio_curve_starts_at_the_initialisation():
    cfg = _cfg(model="uwm")
    _, rec = T.train(cfg, quiet=True)
    T.provenance.set_determinism(cfg.seed, cfg.threads)
    assert rec["ratio_curve"][0] == [0, T.build_model(cfg).action_ratio()]
    assert [s for s, _ in rec["ratio_curve"][1:]] == [s + 1 for s, _ in rec["loss_curve"]]


def test_random_fed_actions_are_independent_of_the_target():
    import numpy as np

    true = T.jepa_batch(_cfg(target="teacher"), np.random.default_rng(0), 400)
    rand = T.jepa_batch(_cfg(target="teacher", fed_actions="random"), np.random.default_rng(0), 400)
    assert torch.equal(true[3], rand[3])  # the same target sequences ...
    assert torch.equal(true[2], true[4][:, -5:])  # ... teacher forcing feeds their actions,
    agree = (rand[2] == rand[4][:, -5:]).float().mean().item()
    assert 0.1 < agree < 0.3  # the random protocol agrees only by chance (1/5)
    with pytest.raises(ValueError, match="teacher-target protocol"):
        _cfg(target="counterfactual", fed_actions="random")


def test_chunked_batches_cover_every_step():
    cfg = _cfg(model="lstm", steps=T.DATA_CHUNK + 3)
    import numpy as np

    got = list(T.batches(cfg, np.random.default_rng(0)))
    assert len(got) == cfg.steps and all(b[0].shape[0] == cfg.batch for b in got)


def test_unloadable_cached_run_is_trained_again(tmp_path, caplog):
    cfg = _cfg(model="lstm", steps=4)
    R.get_or_train(cfg, tmp_path)
    (tmp_path / R.run_key(cfg) / "model.pt").write_bytes(b"truncated")
    _, rec = R.get_or_train(cfg, tmp_path)
    assert "could not be loaded" in caplog.text
    R.load_run(tmp_path / R.run_key(cfg))  # the cache holds a good run again


def test_train_many_says_what_it_reuses(tmp_path, caplog):
    import logging

    caplog.set_level(logging.INFO, logger="uwm")
    cfgs = [_cfg(model="lstm", seed=s, steps=4) for s in (1, 2)]
    R.train_many(cfgs[:1], cache=tmp_path)
    caplog.clear()
    R.train_many(cfgs, cache=tmp_path)
    assert "1 of 2 runs cached; training 1" in caplog.text and caplog.text.count("trained ") == 1
    caplog.clear()
    R.train_many(cfgs, cache=tmp_path)  # all cached: still said
    assert "2 of 2 runs cached; training 0" in caplog.text


@pytest.mark.parametrize("level", ["INFO", "WARNING"])
def test_a_worker_prints_its_status_lines_at_the_callers_level(tmp_path, monkeypatch, capsys, level):
    """`train_task` in a fresh worker process (no log handler, the root at WARNING): its
    "trained ..." lines follow the level `train_many` passed, so a quiet command's are quiet."""
    import logging

    root, pkg = logging.getLogger(), logging.getLogger("uwm")
    before = root.level, pkg.level
    monkeypatch.setattr(root, "handlers", [])
    root.setLevel(logging.WARNING)  # setLevel, not the attribute: it clears the loggers' level caches
    pkg.setLevel(logging.NOTSET)
    try:
        R.train_task([_cfg(model="lstm", steps=4)], tmp_path, level=getattr(logging, level))
    finally:
        root.handlers.clear()  # the handler basicConfig added writes to the captured stream
        root.setLevel(before[0])
        pkg.setLevel(before[1])
    err = capsys.readouterr().err
    assert ("run cache: trained" in err) == (level == "INFO"), err


def test_a_kept_testbed_stream_is_the_simulated_one(tmp_path):
    """The first run on a testbed keeps its stream; a run of another model on the same seed reads
    it back; both train exactly as without the folder (lone and in an ensemble)."""
    from uwm import ensemble

    lstm = T.TrainConfig(model="lstm", testbed="ring", target="teacher", steps=6, log_every=2)
    uwm = replace(lstm, model="uwm")
    plain = T.train(lstm, quiet=True)[1]["loss_curve"]
    kept = T.train(lstm, quiet=True, streams=tmp_path)[1]["loss_curve"]
    files = list(tmp_path.glob("*.npz"))
    assert len(files) == 1 and files[0] == T.stream_file(lstm, tmp_path) == T.stream_file(uwm, tmp_path)
    assert plain == kept
    read = T.train(lstm, quiet=True, streams=tmp_path)[1]["loss_curve"]
    assert read == plain
    assert ensemble.train_ensemble([uwm, replace(uwm, seed=7)], streams=tmp_path)[0][1]["loss_curve"] == \
        ensemble.train_ensemble([uwm, replace(uwm, seed=7)])[0][1]["loss_curve"]
    assert len(list(tmp_path.glob("*.npz"))) == 2  # seed 7's stream kept too
    assert T.stream_file(replace(lstm, seed=8), tmp_path) != files[0]
    assert T.stream_file(replace(lstm, target="counterfactual"), tmp_path) != files[0]
    for a, b in zip(T.batches(lstm, np.random.default_rng(lstm.seed)),
                    T.batches(lstm, np.random.default_rng(0), streams=tmp_path)):  # the file, not the generator
        assert all(torch.equal(x, y) and x.dtype == y.dtype for x, y in zip(a, b))


@pytest.mark.skipif(torch.cuda.is_available(), reason="this machine has a CUDA device")
def test_device_cuda_without_a_gpu_is_one_sentence(tmp_path):
    import subprocess
    import sys

    out = subprocess.run([sys.executable, "-m", "uwm", "train", "--device", "cuda", "--steps", "2",
                          "--out", str(tmp_path / "r")], capture_output=True, text=True)
    assert out.returncode == 2
    assert out.stderr.strip().count("\n") == 0 and "no CUDA device" in out.stderr, out.stderr
    assert not (tmp_path / "r" / "record.json").exists()
