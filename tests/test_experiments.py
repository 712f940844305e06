"""The experiment registry's plan and `run all` (what `make data` runs): plan = what is trained,
a second call reuses every run, and the data do not depend on having been interrupted."""
import json

import pytest

from uwm import experiments as ex
from uwm import train as T


def test_planned_runs_are_the_runs_compute_trains(monkeypatch, tmp_path, smoke_validation):
    from uwm import protocols

    monkeypatch.setenv("UWM_RUNS", str(smoke_validation[1]))
    asked = []
    real = T.train_many
    monkeypatch.setattr(T, "train_many", lambda cfgs, *a, **k: asked.extend(cfgs) or real(cfgs, *a, **k))
    protocols.forget_defaults()
    with protocols.data_dir(tmp_path / "data"):
        protocols.default("smoke")  # the validated defaults first (they train on the validation seeds)
        asked.clear()
        plan = ex.planned_runs("invariants", "smoke")
    assert asked == [] and len(plan) == 2  # planning trains nothing
    ex.run_experiment("invariants", "smoke", out_dir=tmp_path / "data")
    assert asked == plan
    protocols.forget_defaults()
    assert ex.planned_runs("theorem", "smoke") == []  # trains nothing, and is not even run


@pytest.mark.slow
def test_run_all_trains_once_and_resumes(monkeypatch, tmp_path, smoke_validation):
    monkeypatch.setenv("UWM_RUNS", str(smoke_validation[1]))  # the validations' runs are there already
    from uwm import protocols

    keep = ("invariants", "blind_rollout", *ex.VALIDATION)
    monkeypatch.setattr(ex, "REGISTRY", {k: ex.REGISTRY[k] for k in keep})
    protocols.forget_defaults()
    first = json.loads(ex.run_all("smoke", out_dir=tmp_path / "a").read_text())
    n = first["summary"]["runs"]
    validated = [r for r in first["rows"] if set(r["used_by"]) & set(ex.VALIDATION)]
    assert validated and all(r["cached"] for r in validated)
    assert first["summary"]["trained"] == n - len(validated) and n - len(validated) >= 2 + 6
    used = {tuple(r["used_by"]) for r in first["rows"]}
    assert {("invariants",), ("blind_rollout",)} <= used and used <= {(k,) for k in keep}
    assert all(not r["cached"] and r["wall_time_s"] > 0 for r in first["rows"] if r not in validated)
    protocols.forget_defaults()
    second = json.loads(ex.run_all("smoke", out_dir=tmp_path / "b").read_text())
    assert second["summary"]["trained"] == 0 and second["summary"]["cached"] == n
    protocols.forget_defaults()
    for name in ("invariants", "blind_rollout"):
        a, b = (json.loads((tmp_path / d / f"{name}.json").read_text()) for d in "ab")
        a.pop("provenance"), b.pop("provenance")
        assert a == b


def test_run_experiment_evaluates_at_one_fixed_thread_count(tmp_path, monkeypatch):
    import torch

    torch.set_num_threads(2)
    seen = []
    module = ex.REGISTRY["lstm_tuning"].load_module()  # a validation experiment: no universe to record
    monkeypatch.setattr(module, "compute", lambda *a: seen.append(torch.get_num_threads()) or {"config": {}})
    ex.run_experiment("lstm_tuning", "smoke", out_dir=tmp_path)
    assert seen == [ex.EVAL_THREADS]
    assert json.loads((tmp_path / "lstm_tuning.json").read_text())["provenance"]["torch_threads"] == ex.EVAL_THREADS
