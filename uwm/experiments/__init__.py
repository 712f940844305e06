"""The experiment registry: one entry per data file, each experiment one folder.

`uwm/experiments/<name>/` holds everything of one experiment: `compute.py` (`configs(prof,
seeds, universe)`, the runs it trains; `compute(prof, seeds, universe, runner, data_dir) ->
dict`, a JSON-able payload with `config` and per-seed `rows`; and `REQUIRED`, the keys its
notebook reads), `plots.py` (its figures and tables), `prose.py` (its generated
Markdown and captions) and `claims.py` (its claims' rules, registered into `uwm.audit`).
`run_experiment` resolves the profile and the universe once, hands them down, adds the
provenance block and writes the file atomically.

This module imports no training code at import time (`train` and `runs` are imported where
they are used): notebooks and the audit import it to load data files, and must not pull in
torch or the model.
"""
from __future__ import annotations

import functools
import importlib
import json
import logging
import os
import statistics
import time
from dataclasses import dataclass, replace
from pathlib import Path

from .. import datafile, paths, protocols, provenance

log = logging.getLogger(__name__)

# The seed sets and profiles live on the ground floor (`uwm.profiles`); re-exported here for
# the notebooks, which read them as `experiments.REPORTING_SEEDS`.
from ..profiles import (PAPER_SEEDS_3, PAPER_SEEDS_5, PROFILES, REPORTING_SEEDS,  # noqa: F401
                        VALIDATION_SEEDS, Profile, get_profile)


def base_config(prof: Profile, universe: protocols.Universe, **overrides):
    """The default training run of a profile, with overrides (model, target, seed, …), as
    `universe` (resolved: `resolve`) trains it. The learning rate defaults to
    `train.default_lr(model)`."""
    from .. import train

    model = overrides.get("model", "uwm")
    top, vector = protocols.recipe(model, universe)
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

    from .. import runs

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    runs.cache_dir().mkdir(parents=True, exist_ok=True)
    name = study_name(kind, profile)
    study = optuna.create_study(study_name=name, storage=f"sqlite:///{study_file(kind)}",
                                direction=direction, load_if_exists=True)
    return study, name


def study_name(kind: str, profile: str) -> str:
    """The name of search `kind`'s study for `profile` and this code version."""
    from .. import runs

    return f"{kind}-{profile}-{runs.code_version()}"


def study_file(kind: str) -> Path:
    """The SQLite file of search `kind`'s studies, in the run cache."""
    from .. import runs

    return runs.cache_dir() / f"{kind}.sqlite3"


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
    """whether `compute` trains models (through one `runs.train_many` call)"""
    reads: tuple = ()
    """the data files (other experiments) its compute reads, besides the validation files:
    `run_all` evaluates it after them"""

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
    Experiment("regime", "11_regime", "ours: fingerprints against the authors' records, and a search for their regime", "regime",
               reads=("invariants", "collapse", "blind_rollout", "action_binding", "multiverse")),
    Experiment("testbeds", "12_testbeds", "ours: the core experiments on a ring walker (exact belief) and POPGym's position-only CartPole and Pendulum", "testbeds"),
    Experiment("multiverse", "07_multiverse", "the claims' experiments under every reading of the paper's open choices", "multiverse"),
]}
SEARCH_BATCH = 8
"""Trials an Optuna search (`lstm_tuning`, `regime`) asks before it tells any: one batch is one
`train_many` call, whose runs the planner stacks into ensembles over settings. Fixed, not the
number of jobs, so that a search is a function of its own history on any machine: the first
batch of a 24-trial search is trial 0 and the random start-up trials, then two of TPE's."""
EVAL_THREADS = 1
"""torch threads, and BLAS threads of NumPy, SciPy and scikit-learn, of every experiment's
evaluation (`run_experiment`); the runs train at `TrainConfig.threads`, also 1."""
VALIDATION = ("lstm_tuning", "protocol_validation")
"""Experiments that fix the default universe; `run_all` runs them first."""
SEARCHES = ("regime",)
"""Experiments that search (Optuna, batch by batch) inside the default universe: `run_all` runs
them after the union, and lists their runs from their data files (`all_configs`)."""


def required(name: str) -> tuple:
    """The keys experiment `name`'s notebook reads (its compute's `REQUIRED`), read from the
    source without importing it: the compute imports torch, and a notebook that only draws
    from its data file spent most of its start-up importing it for this tuple."""
    path = Path(__file__).parent / REGISTRY[name].module / "compute.py"
    return _required_in(path.read_text(encoding="utf-8"))


@functools.lru_cache(maxsize=64)
def _required_in(source: str) -> tuple:
    """REQUIRED of a compute's source text: parsed once per text (a test session loads data
    files about a thousand times; an edited source is another text)."""
    import ast

    for node in ast.parse(source).body:
        if isinstance(node, ast.Assign) and any(getattr(t, "id", None) == "REQUIRED" for t in node.targets):
            return tuple(ast.literal_eval(node.value))
    return ()


def _validated(name: str, prof: Profile, data_dir) -> dict:
    """The payload of validation experiment `name` in `data_dir`, computed first if absent or of
    another profile (so any experiment can start from an empty folder)."""
    folder = Path(data_dir)
    path = folder / f"{name}.json"
    if path.exists():
        data = datafile.load(name, folder)
        if data.get("profile") == prof.name:
            return data
        log.info("%s is of profile %s; validating for %s again", path, data.get("profile"), prof.name)
    log.info("%s is not in %s yet; running it first", name, folder)
    run_experiment(name, prof.name, None, folder)
    return datafile.load(name, folder)


def resolve(universe: protocols.Universe, prof: Profile, data_dir) -> protocols.Universe:
    """`universe` with what its tuned and calibrated values mean, read once from the files that
    chose them in `data_dir`: lstm_tuning's recipe (always: a universe derived from this one by
    switching to `vector_protocol=tuned` then knows it too) and, for `regime=calibrated`, the
    regime search's reading."""
    recipe = None if universe.vector_recipe else _validated("lstm_tuning", prof, data_dir)["chosen"]["overrides"]
    reading = None
    if universe.regime == "calibrated" and not universe.reading:
        path = Path(data_dir) / "regime.json"
        if not path.exists():
            raise ValueError(f"the universe regime=calibrated needs the regime search's reading, and "
                             f"{datafile.display_path(path)} is absent; run `make data-regime` first")
        reading = datafile.load("regime", data_dir)["chosen"]["reading"]
    return universe.with_resolved(recipe, reading)


def default_universe(prof: Profile, data_dir) -> protocols.Universe:
    """The default universe, resolved: the validated choices of `protocol_validation` (filter
    tying) and `lstm_tuning` (vector protocol) in `data_dir`, the rest from the text
    (`protocols.DEFAULT_RULES`). Runs the validation experiments first if their files are absent."""
    tying = _validated("protocol_validation", prof, data_dir)["chosen"]["filter_tying"]
    tuning = _validated("lstm_tuning", prof, data_dir)["chosen"]
    universe = protocols.Universe(filter_tying=tying, vector_protocol=tuning["protocol"])
    return resolve(universe.with_resolved(tuning["overrides"]), prof, data_dir)


def universe_for(name: str, prof: Profile, data_dir) -> protocols.Universe:
    """The universe experiment `name` runs in: a validation experiment decides the default, so it
    gets the text's reading (each chooses its own universes inside); every other experiment
    the default universe."""
    return protocols.Universe() if name in VALIDATION else default_universe(prof, data_dir)


def _evaluation_threads():
    """Set torch to `EVAL_THREADS` and return the context that holds the BLAS libraries there
    too (`threadpoolctl`). Without it the probes' BLAS took the machine's default of one thread
    per core in each of the evaluation's processes, whatever `OMP_NUM_THREADS` said or did not
    say: `make data` (which sets none) ran two processes of two BLAS threads each on 2 cores."""
    from threadpoolctl import threadpool_limits

    from .. import train

    train.torch.set_num_threads(EVAL_THREADS)
    return threadpool_limits(limits=EVAL_THREADS, user_api="blas")


def run_experiment(name: str, profile: str = "paper", seeds=None, out_dir=paths.DATA,
                   jobs: int = 1, scheduler: str | None = None, device: str = "cpu",
                   done: dict | None = None) -> Path:
    """Run experiment `name` and write `out_dir/<name>.json` (atomically, with provenance).

    The profile and the universe are resolved here, once, and handed down:
    `compute(prof, seeds, universe, runner, data_dir)`. An experiment made of parts (`parts`:
    the multiverse's universes) is computed part by part in `jobs` processes when `jobs` > 1,
    after its runs are trained in one call; `done` holds parts already computed elsewhere
    (`compute_part`, by `evaluate_all`), with their wall times. Either way the parts are then
    assembled by its `compute`, and their time counts in the file's."""
    from .. import runs

    if name not in REGISTRY:
        raise ValueError(f"unknown experiment {name!r}; known: {', '.join(REGISTRY)}")
    prof = get_profile(profile)
    module = REGISTRY[name].load_module()
    seeds = list(seeds) if seeds else None
    universe = universe_for(name, prof, out_dir)
    runner = runs.Runner(jobs=jobs, scheduler=scheduler, device=device)
    t0 = time.perf_counter()
    elsewhere = sum(w for _, w in (done or {}).values())  # parts computed by another process's call
    if done is None and jobs > 1 and hasattr(module, "parts"):
        # its runs first, all in one call (the planner stacks them), then its parts side by side
        runner.train_many(module.configs(prof, seeds, universe))
        done = _compute_parts(name, list(module.parts(prof, seeds, universe)), profile, seeds, out_dir, jobs,
                              scheduler, device)
    # Evaluation at one fixed thread count: otherwise it ran at the machine's default when every
    # run came from the cache and at the training's count when one trained in this process.
    with _evaluation_threads():
        if done:
            payload = module.compute(prof, seeds, universe, runner, Path(out_dir),
                                     done={part: result for part, (result, _) in done.items()})
        else:
            payload = module.compute(prof, seeds, universe, runner, Path(out_dir))
    if name not in VALIDATION:  # the universe the experiment ran in, recorded
        payload.setdefault("config", {})["universe"] = protocols.record(universe)
    wall = time.perf_counter() - t0 + elsewhere
    used = payload.get("seeds") or seeds or []
    out = {"experiment": name, "profile": prof.name,
           "provenance": provenance.provenance(payload.get("config", {}), used, prof.name, wall,
                                               f"python -m uwm run {name} --profile {prof.name}"),
           **payload}
    path = Path(out_dir) / f"{name}.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    provenance.atomic_write_json(path, out)
    return path


def planned_runs(name: str, profile: str = "paper", seeds=None, data_dir=paths.DATA) -> list:
    """Every training config experiment `name` uses, without training or evaluating anything:
    its `configs(prof, seeds, universe)` in the universe it runs in (a search's: its first batch).
    The validation experiments are run first if their files are absent (`default_universe`)."""
    if not REGISTRY[name].trains:
        return []
    prof = get_profile(profile)
    module = REGISTRY[name].load_module()
    return list(module.configs(prof, list(seeds) if seeds else None, universe_for(name, prof, data_dir)))


def run_all(profile: str = "paper", seeds=None, out_dir=paths.DATA, jobs: int = 1,
            scheduler: str | None = None, device: str = "cpu") -> Path:
    """`make data`: plan every experiment's runs, train the union once (longest first, so both
    cores stay busy to the end), then run each experiment from the run cache. Writes
    `out_dir/runs.json`: each run, whether this call trained it or found it cached, its
    training time, and the total wall time of the whole reproduction; a search's diverged runs
    (no record, so no training time) are listed apart, under `diverged`."""
    from .. import runs

    t0 = time.perf_counter()
    walls, plans = {}, {}
    cache = runs.cache_dir()
    # "cached": the run's record was there when this call began; every other run, this call
    # trained (a search's runs too, which are known only once it has run)
    at_start = {p.parent.name for p in cache.glob("*/record.json")} if cache.exists() else set()
    # 1. the validation experiments fix the default universe (on the validation seeds); the
    # Optuna search asks for its runs batch by batch, so its runs are listed from its data
    for name in [n for n in VALIDATION if n in REGISTRY]:
        t1 = time.perf_counter()
        run_experiment(name, profile, None, out_dir, jobs=jobs, scheduler=scheduler, device=device)
        walls[name] = time.perf_counter() - t1
        plans[name] = validation_configs(name, profile, out_dir)
    # 2. every other experiment's runs, planned in that universe, trained as one union
    rest = [n for n in REGISTRY if n not in VALIDATION]
    for name in [n for n in rest if n not in SEARCHES]:
        plans[name] = planned_runs(name, profile, seeds, out_dir)
    todo = list(dict.fromkeys(c for n in rest if n not in SEARCHES for c in plans[n]))
    t1 = time.perf_counter()
    runs.train_many(todo, jobs=jobs, scheduler=scheduler, device=device)
    t_train = time.perf_counter() - t1
    # 3. each experiment from the run cache, side by side where `jobs` allows (`evaluate_all`)
    t1 = time.perf_counter()
    walls.update(evaluate_all(rest, profile, seeds, out_dir, jobs, scheduler, device))
    t_eval = time.perf_counter() - t1
    for name in rest:
        if name in SEARCHES:
            plans[name] = validation_configs(name, profile, out_dir)
    union = list(dict.fromkeys(c for cfgs in plans.values() for c in cfgs))
    wall = time.perf_counter() - t0
    diverged = unrecorded_runs(union, plans, cache)
    gone = {d["key"] for d in diverged}
    union = [c for c in union if runs.run_key(c) not in gone]
    cached = {runs.run_key(c) for c in union} & at_start
    rows = []
    for c in union:
        rec = json.loads((cache / runs.run_key(c) / "record.json").read_text())
        rows.append({"key": runs.run_key(c), "model": c.model, "target": c.target,
                     "regulariser": c.regulariser, "seed": c.seed, "steps": c.steps,
                     "cached": runs.run_key(c) in cached, "wall_time_s": rec["wall_time_s"],
                     "ensemble_size": rec.get("ensemble", {}).get("size", 1),
                     "device": rec.get("device", "cpu"),
                     "used_by": [n for n, cfgs in plans.items() if c in cfgs]})
    out = {"experiment": "runs", "profile": get_profile(profile).name,
           "provenance": provenance.provenance({"jobs": jobs, "scheduler": scheduler}, seeds or [],
                                               get_profile(profile).name, wall,
                                               f"python -m uwm run all --profile {profile} --jobs {jobs}"),
           "summary": {"runs": len(union), "trained": len(union) - len(cached), "cached": len(cached),
                       "cache_empty_at_start": not at_start,
                       "jobs": jobs, "cpu_count": os.cpu_count(), "device": device,
                       "wall_time_s": wall, "training_wall_time_s": t_train,
                       "evaluation_wall_time_s": t_eval,
                       "experiment_wall_time_s": walls,
                       "training_time_s_summed": sum(r["wall_time_s"] for r in rows),
                       "diverged": len(diverged)},
           "rows": rows, "diverged": diverged}
    path = Path(out_dir) / "runs.json"
    provenance.atomic_write_json(path, out)
    return path


def unrecorded_runs(union: list, plans: dict, cache: Path) -> list[dict]:
    """The runs of `union` with no record in `cache`, each with the experiments that planned it
    (`plans`: name -> configs). Only a search may have them: its diverged runs keep their weights
    but no record (`runs.save_run` refuses a record with a NaN; the search records the trial as
    diverged), so their training time is unknown. Any other is a broken cache, an error, never
    a row left out quietly."""
    from .. import runs

    out = []
    for c in union:
        if runs.is_cached(c, cache):
            continue
        users = [n for n, cfgs in plans.items() if c in cfgs]
        if set(users) - set(SEARCHES):
            raise datafile.DataFileError(
                f"run {runs.run_key(c)} of {', '.join(users)} has no record in the run cache "
                f"{datafile.display_path(cache)}; run `uwm run all` again to train it")
        out.append({"key": runs.run_key(c), "model": c.model, "target": c.target, "regulariser": c.regulariser,
                    "seed": c.seed, "steps": c.steps, "used_by": users})
    return out


def stages(names) -> list[list[str]]:
    """`names` in stages: each experiment after the ones it reads (`Experiment.reads`), in the
    registry's order within a stage. Experiments of one stage are independent of each other."""
    names, done, out = list(names), set(), []
    while len(done) < len(names):
        ready = [n for n in names if n not in done and set(REGISTRY[n].reads) & set(names) <= done]
        if not ready:
            raise ValueError(f"the experiments {sorted(set(names) - done)} read each other in a circle")
        out.append(ready)
        done |= set(ready)
    return out


def _evaluate_one(name, profile, seeds, out_dir, jobs, scheduler, device="cpu") -> tuple[str, float]:
    t0 = time.perf_counter()
    run_experiment(name, profile, seeds, out_dir, jobs=jobs, scheduler=scheduler, device=device)
    return name, time.perf_counter() - t0


def _evaluate_part(name, part, profile, seeds, out_dir, jobs, scheduler, device="cpu") -> tuple:
    """One part of a parted experiment (`compute_part`), in a worker: (name, part, result, wall).
    Set up as `run_experiment` sets up the whole: same profile, universe and thread count."""
    from .. import runs

    t0 = time.perf_counter()
    prof = get_profile(profile)
    runner = runs.Runner(jobs=jobs, scheduler=scheduler, device=device)
    with _evaluation_threads():
        result = REGISTRY[name].load_module().compute_part(
            prof, list(seeds) if seeds else None, universe_for(name, prof, out_dir), runner, Path(out_dir), part)
    return name, part, result, time.perf_counter() - t0


def _compute_parts(name, keys, profile, seeds, out_dir, jobs, scheduler, device) -> dict:
    """Parts `keys` of experiment `name` in `jobs` processes (one torch thread each): {part:
    (result, wall)}."""
    if not keys:
        return {}
    with _pool(min(jobs, len(keys))) as pool:
        futures = [pool.submit(_evaluate_part, name, k, profile, seeds, out_dir, 1, scheduler, device) for k in keys]
        return {k: (result, wall) for _, k, result, wall in (f.result() for f in futures)}


def _pool(width: int):
    """`width` worker processes (`uwm.pools`: forked from a server that has imported torch and
    the probes' libraries once), whose status lines follow this process's log level."""
    from .. import pools

    return pools.pool(width)


def _unit(fn, args):
    """One unit of `map_units`, in a worker: at the evaluation's thread counts."""
    with _evaluation_threads():
        return fn(*args)


def map_units(fn, units: list, jobs: int) -> list:
    """[fn(*args) for args in units], in order: in this process when `jobs` ≤ 1, otherwise in
    `jobs` worker processes at one torch thread each (`fn` a module-level function, `units`
    and results picklable). Each unit must draw only from its own seeded generators, as every
    evaluation here does, so that the results are those of one process byte for byte. The
    units are handed out in the order given: put the longest first."""
    if jobs <= 1 or len(units) < 2:
        return [fn(*args) for args in units]
    with _pool(min(jobs, len(units))) as pool:
        futures = [pool.submit(_unit, fn, args) for args in units]
        return [f.result() for f in futures]


def parts(name: str, profile: str, seeds, out_dir) -> list:
    """The independent parts experiment `name` can be computed in (`parts` of its compute
    module: the multiverse's universes), or [] when it is computed whole."""
    module = REGISTRY[name].load_module()
    if not hasattr(module, "parts"):
        return []
    prof = get_profile(profile)
    return list(module.parts(prof, list(seeds) if seeds else None, universe_for(name, prof, out_dir)))


def _last_walls(out_dir) -> dict:
    """Each experiment's evaluation wall time in `out_dir/runs.json` from the last `run all`
    (empty without one): it orders the work, and never enters a result."""
    try:
        walls = json.loads((Path(out_dir) / "runs.json").read_text())["summary"]["experiment_wall_time_s"]
    except (OSError, ValueError, KeyError, TypeError):
        return {}
    return {k: float(v) for k, v in walls.items() if isinstance(v, (int, float))}


def evaluate_all(names, profile: str, seeds, out_dir, jobs: int = 1, scheduler: str | None = None,
                 device: str = "cpu") -> dict:
    """Run every experiment of `names` from the run cache and write its data file; returns each
    one's wall time. With `jobs` > 1 the work of one stage (`stages`) runs side by side in
    `jobs` processes, each at one torch thread: whole experiments, and the parts of those that
    have parts (`parts`: the multiverse's universes), each part then assembled into its file in
    this process. The longest work goes first (by the last `runs.json`'s wall times, a part
    getting its share), so that the cores finish together; each unit gets the jobs left over
    for training (a search trains as it goes). The files are those of a serial run: every
    experiment and every part draws from its own seeded generators and reads only the files of
    earlier stages."""
    walls, last = {}, _last_walls(out_dir)
    for stage in stages(names):
        if jobs <= 1 or (len(stage) == 1 and not parts(stage[0], profile, seeds, out_dir)):
            for name in stage:
                walls.update([_evaluate_one(name, profile, seeds, out_dir, jobs, scheduler, device)])
            continue

        units = []  # (expected seconds, name, part or None)
        split = {name: parts(name, profile, seeds, out_dir) for name in stage}
        for name in stage:
            cost = last.get(name, 0.0)
            units += ([(cost / len(split[name]), name, p) for p in split[name]] if split[name]
                      else [(cost, name, None)])
        units.sort(key=lambda u: -u[0])  # stable: a stage's registry order breaks ties
        width = min(jobs, len(units))
        share = max(1, jobs // width)
        done: dict = {name: {} for name in stage if split[name]}
        with _pool(width) as pool:
            futures = [pool.submit(_evaluate_one, name, profile, seeds, out_dir, share, scheduler, device)
                       if part is None else
                       pool.submit(_evaluate_part, name, part, profile, seeds, out_dir, share, scheduler, device)
                       for _, name, part in units]
            for f in futures:
                out = f.result()
                if len(out) == 2:
                    walls[out[0]] = out[1]
                else:
                    done[out[0]][out[1]] = (out[2], out[3])
        for name, results in done.items():
            t0 = time.perf_counter()
            run_experiment(name, profile, seeds, out_dir, jobs=jobs, scheduler=scheduler, device=device,
                           done=results)
            walls[name] = time.perf_counter() - t0 + sum(w for _, w in results.values())
    return {name: walls[name] for name in names}


def plan(names, profile: str = "paper", seeds=None, data_dir=paths.DATA) -> dict:
    """What `run` would train, without training: per experiment its planned runs, how many the
    run cache holds, and an estimate of the training time of the rest.

    The validation experiments' runs are read from their data files, and every other
    experiment is planned in the universe they chose, so the plan needs those files; it never
    runs a validation to make one (`default_universe` would). A search whose finished study for
    this code version is in the run cache is planned from the study (its diverged runs, which
    `run` never trains again, counted apart); otherwise from its data file, or by its first
    batch when it has none. The estimate sums, per missing
    run, the median training time of the runs of the same model, target and steps recorded in
    `data_dir/runs.json` (None when no such run is recorded)."""
    from .. import runs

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
        missing = [c for c in cfgs if not runs.is_cached(c)]
        guesses = [median.get((c.model, c.target, c.steps)) for c in missing]
        return {"runs": len(cfgs), "cached": len(cfgs) - len(missing), "to_train": len(missing),
                "estimate_s": None if None in guesses else sum(guesses)}

    rows, union = [], {}
    for name in names:
        studied = (REGISTRY[name].load_module().study_configs(prof, universe_for(name, prof, data_dir))
                   if name in SEARCHES else None)
        recorded = name in VALIDATION or (name in SEARCHES and (Path(data_dir) / f"{name}.json").exists())
        diverged = []
        if studied is not None:  # this code's finished search: its runs, its diverged ones apart
            cfgs, diverged = studied
        else:
            cfgs = (validation_configs(name, prof.name, data_dir) if recorded
                    else planned_runs(name, prof.name, seeds, data_dir))  # a search unrun: its first batch
        cfgs = [c for c in dict.fromkeys(cfgs) if c not in diverged]
        rows.append({"experiment": name, **summary(cfgs), "diverged": len(diverged)})
        union.update(dict.fromkeys(cfgs))  # a run two experiments share is trained once
    return {"profile": prof.name, "rows": rows, "total": summary(list(union))}


def validation_configs(name: str, profile: str, data_dir) -> list:
    """Every run validation (or search) experiment `name` trained, rebuilt from its data file."""
    data = datafile.load(name, data_dir)
    prof = get_profile(profile)
    module = REGISTRY[name].load_module()
    return module.all_configs(prof, data, universe_for(name, prof, data_dir))


def load_optional(name: str, data_dir=paths.DATA) -> dict | None:
    """`load`, or None when the file does not exist yet (notebook 03 reads the multiverse this
    way: it is computed after it); a file that exists but is bad still raises."""
    return load(name, data_dir) if (Path(data_dir) / f"{name}.json").exists() else None


def load(name: str, data_dir=paths.DATA, profile: str | None = None) -> dict:
    """The data file of experiment `name`, validated against its schema (`uwm.schemas`) and,
    when given, `profile` (one-sentence DataFileError otherwise)."""
    return datafile.load(name, data_dir, required=required(name), profile=profile)
