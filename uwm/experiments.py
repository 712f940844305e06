"""The experiment registry: one entry per notebook, each writing one `data/<name>.json`.

An experiment module exposes `compute(profile, seeds, jobs) -> dict` (a JSON-able payload with
`config` and per-seed `rows`) and `REQUIRED` (the keys its notebook reads). `run_experiment`
adds the provenance block and writes the file atomically.
"""
from __future__ import annotations

import importlib
import json
import os
import time
from dataclasses import dataclass, replace
from pathlib import Path

from . import datafile, paths, provenance, train

SEEDS_3 = [42, 123, 456]
"""Seeds of the 3-seed experiments (SPEC §4)."""
SEEDS_5 = [42, 123, 456, 789, 2024]
"""Seeds of the context probe (SPEC §4)."""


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
    """default seeds of the 3-seed experiments"""
    seeds5: tuple
    """default seeds of the 5-seed context probe"""


PROFILES = {
    "paper": Profile("paper", 5000, 3000, 1000, 1000, 500, tuple(SEEDS_3), tuple(SEEDS_5)),
    "smoke": Profile("smoke", 30, 30, 120, 100, 50, (42, 123), (42, 123)),
}


def get_profile(name: str) -> Profile:
    if name not in PROFILES:
        raise ValueError(f"unknown profile {name!r}; choose one of {', '.join(PROFILES)}")
    return PROFILES[name]


def base_config(prof: Profile, **overrides) -> train.TrainConfig:
    """The default training run of a profile, with overrides (model, target, seed, …).
    The learning rate defaults to `train.default_lr(model)`."""
    overrides.setdefault("lr", train.default_lr(overrides.get("model", "uwm")))
    cfg = train.TrainConfig(steps=prof.steps, **overrides)
    if cfg.model == "supervised":
        cfg = replace(cfg, steps=prof.supervised_steps)
    return cfg


@dataclass(frozen=True)
class Experiment:
    name: str
    """registry key, data file stem and `make data-<name>` target"""
    notebook: str
    """the notebook that draws it"""
    summary: str
    """one line for `python -m uwm list`"""
    module: str
    """the module holding `compute` and `REQUIRED`"""
    trains: bool = True
    """whether `compute` trains models (through one `train.train_many` call)"""

    def load_module(self):
        return importlib.import_module(f"uwm.{self.module}")


REGISTRY = {e.name: e for e in [
    Experiment("theorem", "00_theorem_check", "Theorem S1 / Corollary S2 checked numerically over U(d)", "theorem",
               trains=False),
    Experiment("invariants", "01_invariants", "30-step blind rollout of a trained predictor: spectral invariants", "invariants"),
    Experiment("collapse", "02_collapse", "collapse dashboard (5 encoders) and the anti-collapse sweep on UWM", "collapse"),
    Experiment("context_probe", "03_context_probe", "held-out linear probe of frozen encoders, 5 seeds, Welch test", "context_probe"),
    Experiment("blind_rollout", "04_blind_rollout", "teacher vs blind R² and top-1 retrieval over horizons", "blind_rollout"),
    Experiment("action_binding", "05_action_binding", "‖H1‖/‖H0‖, action-control battery, hidden-velocity indicator", "action_binding"),
    Experiment("ablations", "06_ablations", "LSTM-CF tuning, supervised control, full-state probe", "ablations"),
]}


def required(name: str) -> tuple:
    return tuple(getattr(REGISTRY[name].load_module(), "REQUIRED", ()))


def run_experiment(name: str, profile: str = "paper", seeds=None, out_dir=paths.DATA,
                   jobs: int = 1, scheduler: str | None = None) -> Path:
    """Run experiment `name` and write `out_dir/<name>.json` (atomically, with provenance)."""
    if name not in REGISTRY:
        raise ValueError(f"unknown experiment {name!r}; known: {', '.join(REGISTRY)}")
    prof = get_profile(profile)
    module = REGISTRY[name].load_module()
    seeds = list(seeds) if seeds else None
    train.RUNNER.update(jobs=jobs, scheduler=scheduler)
    t0 = time.perf_counter()
    payload = module.compute(prof.name, seeds, jobs)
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
    if not REGISTRY[name].trains:
        return []
    module = REGISTRY[name].load_module()

    def record(cfgs, *args, **kwargs):
        raise _Planned(list(cfgs))

    original, train.train_many = train.train_many, record
    try:
        module.compute(get_profile(profile).name, list(seeds) if seeds else None, 1)
    except _Planned as planned:
        return planned.args[0]
    finally:
        train.train_many = original
    raise RuntimeError(f"experiment {name!r} finished without asking train.train_many for its runs")


def run_all(profile: str = "paper", seeds=None, out_dir=paths.DATA, jobs: int = 1,
            scheduler: str | None = None) -> Path:
    """`make data`: plan every experiment's runs, train the union once (longest first, so both
    cores stay busy to the end), then run each experiment from the run cache. Writes
    `out_dir/runs.json`: each run, whether this call trained it or found it cached, its
    training time, and the total wall time of the whole reproduction."""
    t0 = time.perf_counter()
    plans = {name: planned_runs(name, profile, seeds) for name in REGISTRY}
    union = list(dict.fromkeys(c for cfgs in plans.values() for c in cfgs))
    cached = {train.run_key(c) for c in union if train.is_cached(c)}
    train.train_many(union, jobs=jobs, scheduler=scheduler)
    t_train = time.perf_counter() - t0
    walls = {}
    for name in REGISTRY:
        t1 = time.perf_counter()
        run_experiment(name, profile, seeds, out_dir, jobs=jobs, scheduler=scheduler)
        walls[name] = time.perf_counter() - t1
    wall = time.perf_counter() - t0
    rows = []
    for c in union:
        rec = json.loads((train.cache_dir() / train.run_key(c) / "record.json").read_text())
        rows.append({"key": train.run_key(c), "model": c.model, "target": c.target,
                     "regulariser": c.regulariser, "seed": c.seed, "steps": c.steps,
                     "cached": train.run_key(c) in cached, "wall_time_s": rec["wall_time_s"],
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


def load(name: str, data_dir=paths.DATA, profile: str | None = None) -> dict:
    """The data file of experiment `name`, validated against its schema (`uwm.schemas`) and,
    when given, `profile` (one-sentence DataFileError otherwise)."""
    return datafile.load(name, data_dir, required=required(name), profile=profile)
