"""The experiment registry: one entry per data file, each experiment one folder.

`uwm/experiments/<name>/` holds everything of one experiment: `compute.py` (`compute(profile,
seeds, jobs) -> dict`, a JSON-able payload with `config` and per-seed `rows`, and `REQUIRED`,
the keys its notebook reads), `plots.py` (its figures and tables), `prose.py` (its generated
Markdown and captions) and `claims.py` (its claims' rules, registered into `uwm.audit`).
`run_experiment` adds the provenance block and writes the file atomically.

This module imports no training code at import time (`train` is imported where it is used):
the plots, prose and claims of every experiment import it for the seeds and profiles, and must
not pull in torch or the model.
"""
from __future__ import annotations

import importlib
import json
import os
import statistics
import time
from dataclasses import dataclass, replace
from pathlib import Path

from .. import datafile, paths, protocols, provenance

PAPER_SEEDS_3 = (42, 123, 456)
"""The paper's seeds for its 3-seed experiments (the authors' records)."""
PAPER_SEEDS_5 = (42, 123, 456, 789, 2024)
"""The paper's seeds for the 5-seed context probe."""
REPORTING_SEEDS = PAPER_SEEDS_5 + (1, 2, 3, 4, 5)
"""Every headline experiment (01–06) is reported on these ten seeds: the paper's first, so the
paper-matched tables can show the paper's seeds beside all seeds, then five more, chosen
before any run as the smallest positive integers not already used."""
VALIDATION_SEEDS = (9001, 9002, 9003)
"""Seeds on which open protocol choices are made, disjoint from every reporting seed: a choice
is never made on the numbers it is reported with."""
SEEDS_3 = list(PAPER_SEEDS_3)
SEEDS_5 = list(PAPER_SEEDS_5)
assert not set(REPORTING_SEEDS) & set(VALIDATION_SEEDS)


@dataclass(frozen=True)
class Profile:
    """How big a run is. `paper` follows the paper's budgets; `smoke` only proves the code runs."""

    name: str
    """paper | smoke"""
    steps: int
    """JEPA optimisation steps (paper: 5000)"""
    supervised_steps: int
    """steps of the supervised control (paper: 3000)"""
    n_train: int
    """probe / readout training examples (paper: 1000)"""
    n_eval: int
    """held-out evaluation examples (paper: 500 for the indicator, 1000 for the context probe)"""
    n_candidates: int
    """retrieval candidates (paper: 500)"""
    seeds3: tuple
    """default seeds of the experiments the paper ran on 3 seeds"""
    seeds5: tuple
    """default seeds of the context probe (the paper: 5 seeds)"""


PROFILES = {
    "paper": Profile("paper", 5000, 3000, 1000, 1000, 500, REPORTING_SEEDS, REPORTING_SEEDS),
    # smoke: only proves the code runs end to end; two seeds, the fewest that give every group
    # of rows a spread and the seed-consistency checks something to compare
    "smoke": Profile("smoke", 12, 12, 80, 60, 50, (42, 123), (42, 123)),
}


def get_profile(name: str) -> Profile:
    if name not in PROFILES:
        raise ValueError(f"unknown profile {name!r}; choose one of {', '.join(PROFILES)}")
    return PROFILES[name]


CURRENT_PROFILE: list = []
"""The profile of the experiment being computed (`run_experiment`), for `uwm.protocols`."""


def base_config(prof: Profile, **overrides) -> train.TrainConfig:
    """The default training run of a profile, with overrides (model, target, seed, …), as the
    active universe (`uwm.protocols`) trains it. The learning rate defaults to
    `train.default_lr(model)`."""
    from .. import train

    model = overrides.get("model", "uwm")
    universe = protocols.active(prof.name)
    top, vector = protocols.recipe(model, universe, prof.name)
    overrides = {**top, **overrides}  # the experiment's explicit settings win over the recipe
    overrides.setdefault("lr", train.default_lr(model))
    cfg = train.TrainConfig(steps=prof.steps, **overrides)
    if vector:
        cfg = replace(cfg, vector=replace(cfg.vector, **vector))
    if cfg.model == "supervised":
        cfg = replace(cfg, steps=prof.supervised_steps)
    return protocols.apply(cfg, universe)


def optuna_study(kind: str, profile: str, direction: str):
    """The Optuna study of search `kind` (the vector-protocol search, the regime search) in its
    SQLite file under the run cache, and its name: one study per profile and code version, so a
    search resumes from its own history and a code edit starts a new one."""
    import optuna

    from .. import train

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    folder = train.cache_dir()
    folder.mkdir(parents=True, exist_ok=True)
    name = f"{kind}-{profile}-{train.code_version()}"
    study = optuna.create_study(study_name=name, storage=f"sqlite:///{folder / f'{kind}.sqlite3'}",
                                direction=direction, load_if_exists=True)
    return study, name


@dataclass(frozen=True)
class Experiment:
    name: str
    """registry key, data file stem and `make data-<name>` target"""
    notebook: str
    """the notebook that draws it"""
    summary: str
    """one line for `python -m uwm list`"""
    module: str
    """the experiment's folder under `uwm/experiments/` (its `compute.py` holds `compute`, `REQUIRED`)"""
    trains: bool = True
    """whether `compute` trains models (through one `train.train_many` call)"""

    def load_module(self):
        return importlib.import_module(f"uwm.experiments.{self.module}.compute")


REGISTRY = {e.name: e for e in [
    Experiment("theorem", "00_theorem_check", "Theorem S1 / Corollary S2 checked numerically over U(d)", "theorem",
               trains=False),
    Experiment("invariants", "01_invariants", "30-step blind rollout of a trained predictor: spectral invariants", "invariants"),
    Experiment("collapse", "02_collapse", "collapse dashboard (5 encoders) and the anti-collapse sweep on UWM", "collapse"),
    Experiment("context_probe", "03_context_probe", "held-out linear probe of frozen encoders on the ten reporting seeds, Welch test", "context_probe"),
    Experiment("blind_rollout", "04_blind_rollout", "teacher vs blind R² and top-1 retrieval over horizons", "blind_rollout"),
    Experiment("action_binding", "05_action_binding", "‖H1‖/‖H0‖, action-control battery, hidden-velocity indicator", "action_binding"),
    Experiment("ablations", "06_ablations", "LSTM-CF tuning, supervised control, full-state probe", "ablations"),
    Experiment("lstm_tuning", "02_collapse", "Optuna search of the vector JEPA protocol on the validation seeds", "lstm_tuning"),
    Experiment("protocol_validation", "07_multiverse", "default filter tying chosen on the validation seeds", "protocol_validation"),
    Experiment("predictors", "08_predictors", "ours: Lie, Transformer, diagonal-SSM and neural-ODE predictors; the orbit target", "predictors"),
    Experiment("belief", "09_belief", "ours: the latents against the exact posterior of a grid filter", "belief"),
    Experiment("regime", "11_regime", "ours: fingerprints against the authors' records, and a search for their regime", "regime"),
    Experiment("multiverse", "07_multiverse", "the claims' experiments under every reading of the paper's open choices", "multiverse"),
]}
EVAL_THREADS = 1
"""torch threads of every experiment's evaluation (`run_experiment`); the runs train at
`TrainConfig.threads`, also 1."""
VALIDATION = ("lstm_tuning", "protocol_validation")
"""Experiments that fix the default universe; `run_all` runs them first."""
SEARCHES = ("regime",)
"""Experiments that search (Optuna, batch by batch) inside the default universe: `run_all` runs
them after the union, and lists their runs from their data files (`all_configs`)."""


def required(name: str) -> tuple:
    return tuple(getattr(REGISTRY[name].load_module(), "REQUIRED", ()))


def run_experiment(name: str, profile: str = "paper", seeds=None, out_dir=paths.DATA,
                   jobs: int = 1, scheduler: str | None = None) -> Path:
    """Run experiment `name` and write `out_dir/<name>.json` (atomically, with provenance)."""
    from .. import train

    if name not in REGISTRY:
        raise ValueError(f"unknown experiment {name!r}; known: {', '.join(REGISTRY)}")
    prof = get_profile(profile)
    module = REGISTRY[name].load_module()
    seeds = list(seeds) if seeds else None
    train.RUNNER.update(jobs=jobs, scheduler=scheduler)
    # Evaluation at one fixed thread count: otherwise it ran at the machine's default when every
    # run came from the cache and at the training's count when one trained in this process.
    train.torch.set_num_threads(EVAL_THREADS)
    t0 = time.perf_counter()
    CURRENT_PROFILE.append(prof.name)
    try:
        with protocols.data_dir(out_dir):
            payload = module.compute(prof.name, seeds, jobs)
            if name not in VALIDATION:  # the universe the experiment ran in, recorded
                payload.setdefault("config", {})["universe"] = protocols.record()
    finally:
        CURRENT_PROFILE.pop()
    wall = time.perf_counter() - t0
    used = payload.get("seeds") or seeds or []
    out = {"experiment": name, "profile": prof.name,
           "provenance": provenance.provenance(payload.get("config", {}), used, prof.name, wall,
                                               f"python -m uwm run {name} --profile {prof.name}"),
           **payload}
    path = Path(out_dir) / f"{name}.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    provenance.atomic_write_json(path, out)
    return path


class _Planned(Exception):
    """Carries the configs an experiment asked `train.train_many` for (see `planned_runs`)."""


def planned_runs(name: str, profile: str = "paper", seeds=None) -> list:
    """Every training config experiment `name` uses, without training or evaluating anything.

    Each `compute` asks `train.train_many` for all its runs at once, before any evaluation;
    intercepting that one call gives exactly the list `compute` would train, with no second
    copy of each experiment's config logic to drift out of step."""
    from .. import train

    if not REGISTRY[name].trains:
        return []
    module = REGISTRY[name].load_module()
    if name not in VALIDATION and all(v in REGISTRY for v in VALIDATION):
        protocols.default(get_profile(profile).name)  # runs the validation first if its files are absent

    def record(cfgs, *args, **kwargs):
        raise _Planned(list(cfgs))

    original, train.train_many = train.train_many, record
    CURRENT_PROFILE.append(get_profile(profile).name)
    try:
        module.compute(get_profile(profile).name, list(seeds) if seeds else None, 1)
    except _Planned as planned:
        return planned.args[0]
    finally:
        train.train_many = original
        CURRENT_PROFILE.pop()
    raise RuntimeError(f"experiment {name!r} finished without asking train.train_many for its runs")


def run_all(profile: str = "paper", seeds=None, out_dir=paths.DATA, jobs: int = 1,
            scheduler: str | None = None) -> Path:
    """`make data`: plan every experiment's runs, train the union once (longest first, so both
    cores stay busy to the end), then run each experiment from the run cache. Writes
    `out_dir/runs.json`: each run, whether this call trained it or found it cached, its
    training time, and the total wall time of the whole reproduction."""
    from .. import train

    t0 = time.perf_counter()
    walls, plans, cached = {}, {}, set()
    # 1. the validation experiments fix the default universe (on the validation seeds); the
    # Optuna search asks for its runs batch by batch, so its runs are listed from its data
    for name in [n for n in VALIDATION if n in REGISTRY]:
        before = {p.parent.name for p in train.cache_dir().glob("*/record.json")} if train.cache_dir().exists() else set()
        t1 = time.perf_counter()
        run_experiment(name, profile, None, out_dir, jobs=jobs, scheduler=scheduler)
        walls[name] = time.perf_counter() - t1
        plans[name] = validation_configs(name, profile, out_dir)
        cached |= {train.run_key(c) for c in plans[name] if train.run_key(c) in before}
    protocols.forget_defaults()
    # 2. every other experiment's runs, planned in that universe, trained as one union
    rest = [n for n in REGISTRY if n not in VALIDATION]
    with protocols.data_dir(out_dir):
        for name in [n for n in rest if n not in SEARCHES]:
            plans[name] = planned_runs(name, profile, seeds)
    todo = list(dict.fromkeys(c for n in rest if n not in SEARCHES for c in plans[n]))
    cached |= {train.run_key(c) for c in todo if train.is_cached(c)}
    t1 = time.perf_counter()
    train.train_many(todo, jobs=jobs, scheduler=scheduler)
    t_train = time.perf_counter() - t1
    union = list(dict.fromkeys(c for cfgs in plans.values() for c in cfgs))
    # 3. each experiment from the run cache
    for name in rest:
        t1 = time.perf_counter()
        run_experiment(name, profile, seeds, out_dir, jobs=jobs, scheduler=scheduler)
        walls[name] = time.perf_counter() - t1
        if name in SEARCHES:
            plans[name] = validation_configs(name, profile, out_dir)
    wall = time.perf_counter() - t0
    rows = []
    for c in union:
        rec = json.loads((train.cache_dir() / train.run_key(c) / "record.json").read_text())
        rows.append({"key": train.run_key(c), "model": c.model, "target": c.target,
                     "regulariser": c.regulariser, "seed": c.seed, "steps": c.steps,
                     "cached": train.run_key(c) in cached, "wall_time_s": rec["wall_time_s"],
                     "ensemble_size": rec.get("ensemble", {}).get("size", 1),
                     "used_by": [n for n, cfgs in plans.items() if c in cfgs]})
    out = {"experiment": "runs", "profile": get_profile(profile).name,
           "provenance": provenance.provenance({"jobs": jobs, "scheduler": scheduler}, seeds or [],
                                               get_profile(profile).name, wall,
                                               f"python -m uwm run all --profile {profile} --jobs {jobs}"),
           "summary": {"runs": len(union), "trained": len(union) - len(cached), "cached": len(cached),
                       "jobs": jobs, "cpu_count": os.cpu_count(),
                       "wall_time_s": wall, "training_wall_time_s": t_train,
                       "experiment_wall_time_s": walls,
                       "training_time_s_summed": sum(r["wall_time_s"] for r in rows)},
           "rows": rows}
    path = Path(out_dir) / "runs.json"
    provenance.atomic_write_json(path, out)
    return path


def plan(names, profile: str = "paper", seeds=None, data_dir=paths.DATA) -> dict:
    """What `run` would train, without training: per experiment its planned runs, how many the
    run cache holds, and an estimate of the training time of the rest.

    The validation experiments' runs are read from their data files, and every other
    experiment is planned in the universe they chose, so the plan needs those files; it never
    runs a validation to make one (`protocols.default` would). The estimate sums, per missing
    run, the median training time of the runs of the same model, target and steps recorded in
    `data_dir/runs.json` (None when no such run is recorded)."""
    from .. import train

    prof = get_profile(profile)
    names = list(names)
    for v in VALIDATION:
        path = Path(data_dir) / f"{v}.json"
        if not path.exists() or json.loads(path.read_text(encoding="utf-8")).get("profile") != prof.name:
            raise datafile.DataFileError(
                f"the plan needs {datafile.display_path(path)} of profile {prof.name}, which fixes the default "
                f"universe; run `uwm run {v} --profile {prof.name} --out {datafile.display_path(Path(data_dir))}` first")
    times: dict = {}
    runs_file = Path(data_dir) / "runs.json"
    if runs_file.exists():
        for r in json.loads(runs_file.read_text(encoding="utf-8")).get("rows", []):
            times.setdefault((r["model"], r["target"], r["steps"]), []).append(r["wall_time_s"])
    median = {k: statistics.median(v) for k, v in times.items()}

    def summary(cfgs) -> dict:
        missing = [c for c in cfgs if not train.is_cached(c)]
        guesses = [median.get((c.model, c.target, c.steps)) for c in missing]
        return {"runs": len(cfgs), "cached": len(cfgs) - len(missing), "to_train": len(missing),
                "estimate_s": None if None in guesses else sum(guesses)}

    rows, union = [], {}
    with protocols.data_dir(data_dir):
        for name in names:
            recorded = name in VALIDATION or (name in SEARCHES and (Path(data_dir) / f"{name}.json").exists())
            cfgs = list(dict.fromkeys(validation_configs(name, prof.name, data_dir) if recorded
                                      else planned_runs(name, prof.name, seeds)))  # a search unrun: its first batch
            rows.append({"experiment": name, **summary(cfgs)})
            union.update(dict.fromkeys(cfgs))  # a run two experiments share is trained once
    return {"profile": prof.name, "rows": rows, "total": summary(list(union))}


def validation_configs(name: str, profile: str, data_dir) -> list:
    """Every run validation (or search) experiment `name` trained, rebuilt from its data file."""
    data = datafile.load(name, data_dir)
    prof = get_profile(profile)
    module = REGISTRY[name].load_module()
    return module.all_configs(prof, data)


def load_optional(name: str, data_dir=paths.DATA) -> dict | None:
    """`load`, or None when the file does not exist yet (a later notebook computes it); a file
    that exists but is bad still raises."""
    return load(name, data_dir) if (Path(data_dir) / f"{name}.json").exists() else None


def load(name: str, data_dir=paths.DATA, profile: str | None = None) -> dict:
    """The data file of experiment `name`, validated against its schema (`uwm.schemas`) and,
    when given, `profile` (one-sentence DataFileError otherwise)."""
    return datafile.load(name, data_dir, required=required(name), profile=profile)
