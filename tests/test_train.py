"""The training loop: determinism, records, checkpoints, the run cache, divergence."""
import json
import math
from dataclasses import replace

import pytest
import torch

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
    T.save_run(model, rec, tmp_path)
    torch.load(tmp_path / "model.pt", weights_only=True)  # no pickled code inside
    loaded, rec2 = T.load_run(tmp_path)
    assert rec2["loss_curve"] == rec["loss_curve"]
    for (k, v), (k2, v2) in zip(model.state_dict().items(), loaded.state_dict().items()):
        assert k == k2 and torch.equal(v, v2)


def test_run_cache_trains_once(tmp_path, monkeypatch):
    calls = []
    real = T.train
    monkeypatch.setattr(T, "train", lambda cfg, quiet=True: calls.append(cfg) or real(cfg, quiet))
    cfg = _cfg(model="lstm")
    T.get_or_train(cfg, tmp_path)
    T.get_or_train(cfg, tmp_path)
    assert len(calls) == 1
    assert T.run_key(cfg) != T.run_key(replace(cfg, seed=cfg.seed + 1))


def test_parallel_runs_equal_serial(tmp_path):
    cfgs = [_cfg(model="lstm", seed=s, steps=6) for s in (1, 2)]
    serial = [r["loss_curve"] for _, r in T.train_many(cfgs, jobs=1, cache=tmp_path / "a")]
    parallel = [r["loss_curve"] for _, r in T.train_many(cfgs, jobs=2, cache=tmp_path / "b")]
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
    serial = [r["loss_curve"] for _, r in T.train_many(cfgs, jobs=1, cache=tmp_path / "a")]
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster:
        remote = T.train_many(cfgs, cache=tmp_path / "b", scheduler=cluster.scheduler_address)
    assert serial == [r["loss_curve"] for _, r in remote]
