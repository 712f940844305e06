"""The run cache and the planner: every trained run is kept on disk, and many runs are trained
as few tasks.

`get_or_train(cfg)` returns the trained (model, record) of a run, from the cache when it is
there. A run's folder is named by `run_key`: its config and the hash of the code the result
depends on (`HASHED`: the simulator, the latent's algebra, the models, the training loop and
the ensemble engine). This module is not hashed: scheduling, logging and the cache's own code
can change without retraining anything. `train_many` plans runs into tasks (`plan`: ensembles
of runs the engine can stack, `uwm.ensemble`), trains them `jobs` at a time, and loads every run
from the cache, so an interrupted `make data` resumes where it stopped.

It stands above the loop (`uwm.train`) and the engine (`uwm.ensemble`): it imports both, and
neither imports it.
"""
from __future__ import annotations

import hashlib
import json
import logging
import math
import sys
import time
from contextlib import ExitStack
from dataclasses import dataclass
from pathlib import Path

import torch
from tqdm import tqdm

from . import ensemble, paths, provenance
from . import train as T
from .train import TrainConfig, build_model

log = logging.getLogger(__name__)

HASHED = ("env.py", "alphabet.py", "density.py", "model.py", "baselines.py", "train.py", "ensemble.py",
          "testbeds/__init__.py", "testbeds/base.py", "testbeds/ring.py", "testbeds/popgym_envs.py")
"""The sources a trained run depends on, hashed into its key (CONTRIBUTING.md): what it
computes. This module, the probes, the experiments and the plots are not: they never change a
trained model."""


def code_text(source: str) -> str:
    """What a source computes: its syntax tree without comments and docstrings (every statement
    that is a bare string), so a documentation edit keeps the run cache while any code edit,
    down to a constant, invalidates it."""
    import ast

    tree = ast.parse(source)
    for node in ast.walk(tree):
        body = getattr(node, "body", None)
        if isinstance(body, list):
            kept = [s for s in body if not (isinstance(s, ast.Expr) and isinstance(s.value, ast.Constant)
                                            and isinstance(s.value.value, str))]
            node.body = kept or [ast.Pass()]
    return ast.dump(tree, include_attributes=False)


_VERSIONS: dict = {}
"""code_version's results by the sources' bytes: parsing and dumping six syntax trees took 0.3 s,
and every run key asked for it (most of a smoke experiment's time). Keyed by the bytes, not by the
path, so an edited source is hashed again."""


def code_version(folder: Path | None = None) -> str:
    """Hash of the sources a trained run depends on (`HASHED`): editing their code invalidates the
    cache; editing their comments or docstrings does not. The tree's dump can differ between
    Python versions, so the cache is also per Python version."""
    folder = Path(__file__).parent if folder is None else Path(folder)
    sources = [(folder / name).read_bytes() for name in HASHED]
    key = hashlib.sha256(b"\0".join(sources)).digest()
    if key not in _VERSIONS:
        h = hashlib.sha256()
        for name, src in zip(HASHED, sources):
            h.update(name.encode() + b"\0" + code_text(src.decode("utf-8")).encode())
        _VERSIONS[key] = h.hexdigest()[:12]
    return _VERSIONS[key]


def run_key(cfg: TrainConfig) -> str:
    blob = json.dumps(cfg.to_dict(), sort_keys=True) + code_version()
    return f"{cfg.model}-{cfg.target}-{cfg.regulariser}-s{cfg.seed}-" + hashlib.sha256(
        blob.encode()).hexdigest()[:12]


def save_run(model, record: dict, out: Path) -> None:
    """Write `model.pt` (tensors only) and `record.json` atomically into folder `out`."""
    import io

    out.mkdir(parents=True, exist_ok=True)
    buf = io.BytesIO()
    torch.save({"state_dict": model.state_dict(), "config": record["config"]}, buf)
    provenance.atomic_write_bytes(out / "model.pt", buf.getvalue())
    provenance.atomic_write_json(out / "record.json", record)  # written last: marks completion


def load_run(out: Path):
    """Load a saved run, on the CPU whatever device trained it (evaluation runs there).
    `weights_only=True`: a checkpoint can never execute code."""
    ckpt = torch.load(Path(out) / "model.pt", weights_only=True, map_location="cpu")
    cfg = TrainConfig.from_dict(ckpt["config"])
    model = build_model(cfg)
    model.load_state_dict(ckpt["state_dict"])
    record = json.loads((Path(out) / "record.json").read_text())
    return model.eval(), record


def cache_dir() -> Path:
    """The run cache: `runs/` at the repo root, or $UWM_RUNS (smoke runs and tests use their
    own folder so they never mix with paper-profile runs)."""
    import os

    return Path(os.environ.get("UWM_RUNS") or paths.ROOT / "runs")


def lock(cfg: TrainConfig, cache: Path | None, timeout: float = -1):
    """A file lock per run key (`filelock`): two processes sharing a cache never train the same
    run twice; the second waits (timeout −1) or, with timeout 0, passes the run over."""
    from filelock import FileLock

    folder = cache or cache_dir()
    folder.mkdir(parents=True, exist_ok=True)
    return FileLock(str(folder / f"{run_key(cfg)}.lock"), timeout=timeout)


def load_cached(folder: Path):
    """The cached (model, record) in `folder`, or None when absent or damaged (a damaged run, or
    one removed by another process between the check and the load, is trained again)."""
    if not (folder / "record.json").exists():
        return None
    try:
        return load_run(folder)
    except Exception as e:  # torch.load and json raise many types on a damaged file
        log.warning("run cache: %s could not be loaded (%s); training it again",
                    folder.name, type(e).__name__)
        return None


def get_or_train(cfg: TrainConfig, cache: Path | None = None, quiet: bool = True):
    """The trained (model, record) for `cfg`, from the run cache when it is there.

    Runs the ensemble engine can stack are trained by it even alone (an ensemble of one), so a
    run's numbers never depend on which other runs happened to need training with it."""
    model, record, _ = fetch(cfg, cache, quiet)
    return model, record


def streams_dir(cache: Path | None) -> Path:
    """Where the testbeds' training streams are kept (`train.batches`): beside the runs, one folder
    per code version, so a code edit never reads a stream its code would not simulate."""
    return (cache or cache_dir()) / "streams" / code_version()


def fetch(cfg: TrainConfig, cache: Path | None, quiet: bool, device: str = "cpu"):
    """`get_or_train`, and whether this call trained the run (False: it was cached, or another
    process trained it while this one waited on the lock); a run it trains trains on `device`."""
    folder = (cache or cache_dir()) / run_key(cfg)
    with lock(cfg, cache):
        hit = load_cached(folder)
        if hit is not None:
            return (*hit, False)
        if ensemble.compatible(cfg):
            result = ensemble.train_ensemble([cfg], quiet=quiet, streams=streams_dir(cache),
                                             device=device)[0]
            if result is None:
                raise T.TrainingDiverged(f"{cfg.model} seed {cfg.seed}: the loss became NaN or "
                                       "infinite; no record was written")
            model, record = result
        else:
            model, record = T.train(cfg, quiet=quiet, streams=streams_dir(cache), device=device)
        save_run(model, record, folder)
    return model.eval(), record, True


def train_task(cfgs: list[TrainConfig], cache: Path | None, device: str = "cpu",
               level: int = logging.INFO) -> list[tuple[str, float]]:
    """Train one planned task on `device`: a lone run, or an ensemble (`ensemble.group_key`).
    Members another process is training (their lock is held) or has finished are passed over.
    `level`: the log level of the command that planned it, which a worker process's status
    lines follow (a quiet command's workers are quiet too)."""
    if not logging.getLogger().handlers:  # a worker process: its status lines are printed
        logging.basicConfig(format="%(message)s")
    if log.getEffectiveLevel() != level:  # ... at the caller's level (in its own process: unchanged)
        logging.getLogger("uwm").setLevel(level)
    t0 = time.perf_counter()
    if len(cfgs) == 1:
        done = cfgs if fetch(cfgs[0], cache, True, device)[2] else []
    else:
        with ExitStack() as held:
            mine = []
            for c in cfgs:
                member = lock(c, cache, timeout=0)
                try:
                    held.enter_context(member)
                except Exception:  # filelock.Timeout: another process has it
                    continue
                if not is_cached(c, cache):
                    mine.append(c)
            results = (ensemble.train_ensemble(mine, streams=streams_dir(cache), device=device)
                       if mine else [])
            for c, res in zip(mine, results):
                if res is not None:
                    save_run(*res, (cache or cache_dir()) / run_key(c))
        done = [c for c, res in zip(mine, results) if res is not None]
    wall = time.perf_counter() - t0
    for c in done:
        log.info("run cache: trained %s in %.0f s (task of %d)", run_key(c), wall, len(cfgs))
    return [(run_key(c), wall) for c in done]


def expected_ms_per_step(cfg: TrainConfig, size: int = 1) -> float:
    """Cost model for ordering tasks (never affects results): ms per step of one run alone,
    rough figures from this package's runs on one core, times `size` × the measured per-run
    share of an ensemble of that size (`ensemble_cost`)."""
    base = {"uwm": 9.0, "mlp": 5.0, "supervised": 5.0}.get(cfg.model, 6.0)
    if cfg.model != "uwm":
        base *= {"ode": 3.0, "lie": 1.2}.get(cfg.vector.predictor, 1.0)
    alone = base + (0.0 if cfg.model == "uwm" else 2e-5 * cfg.batch * cfg.vector.hidden**2)
    return alone * size * ensemble_cost(cfg.model, size)


ENSEMBLE_FALLBACK = {"uwm": 16, "vector": 64}
"""Ensemble sizes used only when `data/bench.json` holds no ensemble measurement (a checkout
that never ran `make bench`): the sizes the committed bench chose on the reference machine."""


def _bench_rows() -> list:
    path = paths.DATA / "bench.json"
    try:
        return json.loads(path.read_text()).get("ensemble", [])
    except (OSError, ValueError):
        return []


def _family(model: str) -> str:
    return "uwm" if model == "uwm" else "vector"


PLANNER_ROWS = {"uwm": "uwm", "vector": "lstm"}
"""The bench's rows the planner reads, per family: UWM-JEPA's for UWM, LSTM-JEPA's (the paper's
shapes) for every vector model; the bench's other kinds (the big vector runs) only report."""


def ensemble_size(model: str) -> int:
    """The ensemble size the planner uses for `model`: the size with the lowest measured ms per
    run-step in `data/bench.json` (UWM-JEPA's for UWM, LSTM-JEPA's for every vector model)."""
    rows = [r for r in _bench_rows() if r["model"] == PLANNER_ROWS[_family(model)]]
    if not rows:
        return ENSEMBLE_FALLBACK[_family(model)]
    return min(rows, key=lambda r: r["ms_per_run_step"])["size"]


def ensemble_cost(model: str, size: int) -> float:
    """Measured ms per run-step at `size` over ms at size 1 (1.0 without a measurement)."""
    rows = {r["size"]: r["ms_per_run_step"] for r in _bench_rows()
            if r["model"] == PLANNER_ROWS[_family(model)]}
    if 1 not in rows or not rows:
        return 1.0
    near = min(rows, key=lambda s: abs(s - size))
    return rows[near] / rows[1]


def plan(cfgs: list[TrainConfig]) -> list[list[TrainConfig]]:
    """Tasks for `train_many`: runs equal up to the seed are grouped into ensembles of at most
    `ensemble_size` members (split evenly), the rest stay alone; most expensive task first."""
    groups: dict = {}
    tasks = []
    for c in cfgs:
        key = ensemble.group_key(c)
        if key is None:
            tasks.append([c])
        else:
            groups.setdefault(key, []).append(c)
    for members in groups.values():
        n = math.ceil(len(members) / ensemble_size(members[0].model))
        tasks += [members[i::n] for i in range(n)]
    return sorted(tasks, key=lambda t: -t[0].steps * expected_ms_per_step(t[0], len(t)))


def is_cached(cfg: TrainConfig, cache: Path | None = None) -> bool:
    return ((cache or cache_dir()) / run_key(cfg) / "record.json").exists()


def train_many(cfgs: list[TrainConfig], jobs: int | None = None, cache: Path | None = None,
               scheduler: str | None = None, device: str = "cpu") -> list:
    """Train every config not yet cached, and return the (model, record) pairs in order,
    loaded from the cache.

    The runs are planned into tasks (`plan`: ensembles of runs equal up to the seed, most
    expensive first), run `jobs` at a time (joblib, one torch thread each) or on a Dask
    cluster through joblib's Dask backend when `scheduler` is an address. One log line says how
    many runs were found cached and how many are trained, a progress bar counts finished runs,
    and one line per finished run says what it cost: an interrupted `make data` shows, when
    started again, what it reused."""
    jobs = 1 if jobs is None else jobs
    level = log.getEffectiveLevel()
    unique = list(dict.fromkeys(cfgs))
    todo = [c for c in unique if not is_cached(c, cache)]
    tasks = plan(todo)
    where = f"on the Dask scheduler {scheduler}" if scheduler else f"with {jobs} job(s)"
    log.info("run cache: %d of %d runs cached; training %d in %d task(s) %s",
             len(unique) - len(todo), len(unique), len(todo), len(tasks), where)
    with tqdm(total=len(todo), desc="runs", unit="run", file=sys.stderr, disable=not todo or None,
              mininterval=2.0) as bar:
        if tasks and (jobs > 1 or scheduler):
            import joblib

            def run(backend_kwargs):
                gen = joblib.Parallel(return_as="generator_unordered", **backend_kwargs)(
                    joblib.delayed(train_task)(t, cache, device, level) for t in tasks)
                for done in gen:
                    bar.update(len(done))

            if scheduler:
                from dask.distributed import Client

                # one client: joblib's Dask backend uses the current default client
                with Client(scheduler), joblib.parallel_config(backend="dask"):
                    run({})
            else:
                run({"n_jobs": jobs, "backend": "loky"})
        else:
            for t in tasks:
                bar.update(len(train_task(t, cache, device, level)))
    return [get_or_train(c, cache) for c in cfgs]


@dataclass(frozen=True)
class Runner:
    """How the command that runs an experiment trains: what every `compute` is handed
    (`uwm.experiments.run_experiment`), so a compute never reads a global to learn it."""

    jobs: int = 1
    """parallel training processes (one torch thread each)"""
    scheduler: str | None = None
    """a Dask scheduler's address to train on a cluster, or None"""
    cache: Path | None = None
    """the run cache (None: `cache_dir()`)"""
    device: str = "cpu"
    """where runs train: cpu | cuda (evaluation is always on the CPU; a cached run loads on any
    device, and its record says where it trained)"""

    def train_many(self, cfgs: list[TrainConfig]) -> list:
        """`train_many(cfgs)` with this command's jobs, scheduler, cache and device."""
        return train_many(cfgs, self.jobs, self.cache, self.scheduler, self.device)
