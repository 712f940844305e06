"""The experiment registry's plan and `run all` (what `make data` runs): plan = what is trained,
a second call reuses every run, and the data do not depend on having been interrupted."""
import json

import pytest

from uwm import runs as R
from uwm import experiments as ex


def test_planned_runs_are_the_runs_compute_trains(monkeypatch, tmp_path, smoke_validation):
    """Planning is a plain call of the experiment's `configs` (no training, no interception), and
    it lists exactly what `compute` asks the runner for."""
    monkeypatch.setenv("UWM_RUNS", str(smoke_validation[1]))
    asked = []
    real = R.Runner.train_many
    monkeypatch.setattr(R.Runner, "train_many", lambda self, cfgs: asked.extend(cfgs) or real(self, cfgs))
    ex.default_universe(ex.get_profile("smoke"), tmp_path / "data")  # the validations first (they train)
    asked.clear()
    plan = ex.planned_runs("invariants", "smoke", data_dir=tmp_path / "data")
    assert asked == [] and len(plan) == 2  # planning trains nothing
    ex.run_experiment("invariants", "smoke", out_dir=tmp_path / "data")
    assert asked == plan
    assert ex.planned_runs("theorem", "smoke") == []  # trains nothing, and is not even run


def test_every_compute_takes_the_universe_it_is_handed():
    """The command resolves the profile and the universe once and hands them down: every
    experiment's `compute` and `configs` take them as parameters, none reads a global. An
    experiment computed in parts also takes the parts done elsewhere, by keyword only, and its
    `compute_part` takes the same parameters and the part."""
    import inspect

    for name, e in ex.REGISTRY.items():
        module = e.load_module()
        params = inspect.signature(module.compute).parameters
        handed = ["prof", "seeds", "universe", "runner", "data_dir"]
        if hasattr(module, "parts"):
            assert list(params) == [*handed, "done"] and params["done"].kind is inspect.Parameter.KEYWORD_ONLY, name
            assert list(inspect.signature(module.compute_part).parameters) == [*handed, "part"], name
            assert list(inspect.signature(module.parts).parameters) == ["prof", "seeds", "universe"], name
        else:
            assert list(params) == handed, name
        if e.trains:
            assert list(inspect.signature(module.configs).parameters)[:3] == ["prof", "seeds", "universe"], name


def test_an_experiment_plans_in_the_universe_it_is_given():
    from uwm import protocols

    prof = ex.get_profile("smoke")
    module = ex.REGISTRY["invariants"].load_module()
    phase2 = module.configs(prof, None, protocols.Universe(obs_phase=2))
    plain = module.configs(prof, None, protocols.Universe())
    assert {c.env.obs_phase for c in phase2} == {2} and {c.env.obs_phase for c in plain} == {0}


@pytest.mark.slow
def test_run_all_trains_once_and_resumes(monkeypatch, tmp_path, smoke_validation):
    monkeypatch.setenv("UWM_RUNS", str(smoke_validation[1]))  # the validations' runs are there already
    keep = ("invariants", "blind_rollout", *ex.VALIDATION)
    monkeypatch.setattr(ex, "REGISTRY", {k: ex.REGISTRY[k] for k in keep})
    first = json.loads(ex.run_all("smoke", out_dir=tmp_path / "a").read_text())
    n = first["summary"]["runs"]
    validated = [r for r in first["rows"] if set(r["used_by"]) & set(ex.VALIDATION)]
    assert validated and all(r["cached"] for r in validated)
    assert first["summary"]["trained"] == n - len(validated) and n - len(validated) >= 2 + 6
    used = {tuple(r["used_by"]) for r in first["rows"]}
    assert {("invariants",), ("blind_rollout",)} <= used and used <= {(k,) for k in keep}
    assert all(not r["cached"] and r["wall_time_s"] > 0 for r in first["rows"] if r not in validated)
    second = json.loads(ex.run_all("smoke", out_dir=tmp_path / "b").read_text())
    assert second["summary"]["trained"] == 0 and second["summary"]["cached"] == n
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


def test_stages_put_an_experiment_after_what_it_reads():
    order = [n for stage in ex.stages(list(ex.REGISTRY)) for n in stage]
    assert sorted(order) == sorted(ex.REGISTRY)
    for name, e in ex.REGISTRY.items():
        for dep in e.reads:
            assert order.index(dep) < order.index(name), (dep, name)
    assert ex.stages(["regime", "multiverse"]) == [["multiverse"], ["regime"]]


def test_stages_refuse_a_circle(monkeypatch):
    from dataclasses import replace

    reg = dict(ex.REGISTRY)
    reg["invariants"] = replace(reg["invariants"], reads=("collapse",))
    reg["collapse"] = replace(reg["collapse"], reads=("invariants",))
    monkeypatch.setattr(ex, "REGISTRY", reg)
    with pytest.raises(ValueError, match="in a circle"):
        ex.stages(["invariants", "collapse"])


@pytest.mark.slow
def test_parallel_evaluation_writes_the_files_of_a_serial_one(monkeypatch, tmp_path, smoke_validation):
    """`evaluate_all` with two processes writes byte for byte the files one process writes,
    but for the provenance block (wall times): whole experiments, the multiverse computed
    universe by universe and the belief test's posterior piece by piece in the workers, and
    assembled; so does `run_experiment` of the multiverse alone with two jobs
    (`make data-multiverse`)."""
    import shutil

    monkeypatch.setenv("UWM_RUNS", str(smoke_validation[1]))
    names = ["invariants", "multiverse", "belief"]  # the multiverse recomputes the blind rollout (04) in each universe
    assert ex.parts("multiverse", "smoke", None, smoke_validation[0]) == [0, 1]
    assert ex.parts("belief", "smoke", None, smoke_validation[0]) == [("train", 0), ("eval", 0)]
    for d in "abc":
        shutil.copytree(smoke_validation[0], tmp_path / d)
    ex.evaluate_all(names, "smoke", None, tmp_path / "a", jobs=1)
    walls = ex.evaluate_all(names, "smoke", None, tmp_path / "b", jobs=2)
    assert set(walls) == set(names) and all(w > 0 for w in walls.values())
    ex.run_experiment("multiverse", "smoke", None, tmp_path / "c", jobs=2)
    for name, dirs in [(n, "ab") for n in names] + [("multiverse", "ac")]:
        a, b = (json.loads((tmp_path / d / f"{name}.json").read_text()) for d in dirs)
        assert a.pop("provenance")["command"] == b.pop("provenance")["command"]
        assert json.dumps(a, sort_keys=True) == json.dumps(b, sort_keys=True), (name, dirs)


def test_required_is_read_from_the_source_as_the_module_defines_it():
    """`experiments.required` reads REQUIRED without importing the compute (torch): it must be
    exactly what the imported module holds."""
    for name, e in ex.REGISTRY.items():
        assert ex.required(name) == tuple(e.load_module().REQUIRED), name


def test_a_search_run_without_a_record_is_listed_as_diverged_and_any_other_is_an_error(tmp_path):
    """`run all`'s bookkeeping: a search's diverged run (weights, no record) is listed apart in
    runs.json; a run without a record that another experiment used stops it with one sentence."""
    from uwm import protocols

    prof, u = ex.get_profile("smoke"), protocols.Universe()
    a, b = ex.REGISTRY["invariants"].load_module().configs(prof, None, u)[:2]
    c = ex.REGISTRY["blind_rollout"].load_module().configs(prof, None, u)[0]
    for cfg in (a, c):
        (tmp_path / R.run_key(cfg)).mkdir()
        (tmp_path / R.run_key(cfg) / "record.json").write_text("{}")
    out = ex.unrecorded_runs([a, b, c], {"regime": [a, b], "invariants": [c]}, tmp_path)
    assert [d["key"] for d in out] == [R.run_key(b)] and out[0]["used_by"] == ["regime"]
    with pytest.raises(ex.datafile.DataFileError, match="has no record in the run cache"):
        ex.unrecorded_runs([a, b, c], {"regime": [a, b], "invariants": [b, c]}, tmp_path)


def _a_torch_unit(seed: int, n: int) -> tuple:
    """A unit for `map_units`: a seeded torch computation whose bits depend on the thread count,
    and the log level the unit's process runs at."""
    import logging

    import torch

    g = torch.Generator().manual_seed(seed)
    a = torch.randn(n, n, generator=g, dtype=torch.float64)
    return seed, torch.get_num_threads(), (a @ a.T).sum().item(), logging.getLogger().getEffectiveLevel()


def _blas_threads() -> set:
    from threadpoolctl import threadpool_info

    return {p["num_threads"] for p in threadpool_info() if p["user_api"] == "blas"}


def test_an_evaluation_unit_runs_at_one_blas_thread_whatever_its_process_had():
    """The probes' BLAS (NumPy's OpenBLAS under scikit-learn) follows `EVAL_THREADS` in a unit,
    and in `run_experiment` (the same context): `make data` sets no OMP_NUM_THREADS, and each of
    its two evaluation processes ran two BLAS threads on two cores."""
    from threadpoolctl import threadpool_limits

    import torch

    threads = torch.get_num_threads()
    try:
        with threadpool_limits(limits=2, user_api="blas"):
            assert _blas_threads() == {2}
            assert ex._unit(_blas_threads, ()) == {ex.EVAL_THREADS}
            assert _blas_threads() == {2}  # and given back after the unit
    finally:
        torch.set_num_threads(threads)


def test_map_units_gives_the_serial_results_in_order():
    """`map_units` in two processes returns what one process does, in the units' order, each
    unit at the evaluation's thread count and this process's log level (a quiet command's
    workers are quiet); the regime's fingerprints and calibrated universe use it."""
    import logging

    import torch

    units = [(s, 300) for s in (5, 1, 4, 2, 3)]
    threads, level = torch.get_num_threads(), logging.getLogger().level
    torch.set_num_threads(ex.EVAL_THREADS)
    logging.getLogger().setLevel(logging.ERROR)
    try:
        serial = ex.map_units(_a_torch_unit, units, 1)
        parallel = ex.map_units(_a_torch_unit, units, 2)
    finally:
        torch.set_num_threads(threads)
        logging.getLogger().setLevel(level)
    assert [r[0] for r in serial] == [5, 1, 4, 2, 3]
    assert parallel == serial
    assert {r[1] for r in serial} == {ex.EVAL_THREADS} and {r[3] for r in serial} == {logging.ERROR}
