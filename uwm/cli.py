"""`python -m uwm`: train one run, list or run experiments, check data, audit, benchmark.

Bad input gets one sentence on stderr and exit status 2; no traceback, no partial file.
Status goes through `logging` to stderr (`-v` for more, `-q` for errors only); stdout carries
only what a command is asked for (the audit table, `list`).
"""
from __future__ import annotations

import argparse
import json
import logging
import os
import socket
import sys
import tempfile
from pathlib import Path
from urllib.parse import urlsplit

log = logging.getLogger("uwm")

DEVICES = ("cpu", "cuda")
"""Where `train` and `run` can train (`--device`, `DEVICE=` for make)."""
SCHEDULER_TIMEOUT_S = 3.0
"""How long `--scheduler` may take to accept a TCP connection before the run is refused."""


class UsageError(Exception):
    """A problem with what the user asked for: printed as one line, exit status 2."""


def _writable_dir(path: str) -> Path:
    p = Path(path)
    try:
        p.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise UsageError(f"--out {path}: cannot create the output folder: {(e.strerror or type(e).__name__).lower()}")
    if not os.access(p, os.W_OK):
        raise UsageError(f"--out {path}: the output folder is not writable")
    return p


def _existing_dir(path: str) -> Path:
    p = Path(path)
    if not p.is_dir():
        raise UsageError(f"--data {path}: no such folder")
    return p


def _at_least_one(option: str, value: int) -> None:
    if value < 1:
        raise UsageError(f"{option} must be at least 1, got {value}")


def _check_seeds(seeds) -> None:
    for s in seeds or ():
        if not 0 <= s < 2**32:
            raise UsageError(f"--seeds must be integers from 0 to 2**32 - 1, got {s}")
    if seeds and len(set(seeds)) < len(seeds):
        repeated = next(s for s in seeds if seeds.count(s) > 1)
        raise UsageError(f"--seeds lists {repeated} more than once")


def _probe_scheduler(address: str) -> None:
    """Refuse an address nothing answers on, before anything is created or trained."""
    parts = urlsplit(address)
    try:
        port = parts.port
    except ValueError:
        port = None
    if parts.scheme != "tcp" or not parts.hostname or port is None:
        raise UsageError(f"--scheduler must look like tcp://HOST:PORT, got {address!r}")
    try:
        socket.create_connection((parts.hostname, port), timeout=SCHEDULER_TIMEOUT_S).close()
    except OSError as e:
        why = (f"no answer within {SCHEDULER_TIMEOUT_S:.0f} s" if isinstance(e, TimeoutError)
               else (e.strerror or type(e).__name__).lower())
        raise UsageError(f"--scheduler {address}: no Dask scheduler answers ({why}); "
                         "start one with `dask scheduler` or leave the option out")


def _writable_cache() -> Path:
    """The run cache ($UWM_RUNS or runs/), created and write-tested before any run trains."""
    from . import provenance, runs

    cache = runs.cache_dir()
    try:
        cache.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=cache):
            pass
    except OSError as e:
        raise UsageError(f"run cache {cache} (set by UWM_RUNS) is not writable: "
                         f"{(e.strerror or type(e).__name__).lower()}")
    for p in provenance.remove_stale_tmp(cache, depth=1):
        log.warning("removed %s, left by a killed write", p)
    return cache


def _check_device(device: str) -> None:
    """`--device cuda` on a machine without a usable GPU: one sentence, not a CUDA traceback."""
    if device == "cuda":
        import torch

        if not torch.cuda.is_available():
            raise UsageError("--device cuda: this torch build sees no CUDA device "
                             f"(torch {torch.__version__}); train with --device cpu")


def _cmd_train(args) -> int:
    from . import runs, train

    _at_least_one("--threads", args.threads)
    _check_device(args.device)
    try:
        cfg = train.TrainConfig(model=args.model, target=args.target, regulariser=args.regulariser,
                                steps=args.steps, batch=args.batch,
                                lr=train.default_lr(args.model) if args.lr is None else args.lr,
                                seed=args.seed,
                                threads=args.threads)
    except ValueError as e:
        raise UsageError(str(e))
    out = _writable_dir(args.out)
    try:
        model, record = train.train(cfg, quiet=args.quiet, device=args.device)
    except train.TrainingDiverged as e:
        raise UsageError(f"training diverged: {e}")
    runs.save_run(model, record, out)
    ratio = f", ‖H1‖/‖H0‖ {record['h1_h0_ratio']:.3f}" if "h1_h0_ratio" in record else ""
    log.info("wrote %s and %s: final loss %.4g, %s parameters, %.1f s%s", out / "record.json",
             out / "model.pt", record["final_loss"], record["parameters"]["total"], record["wall_time_s"], ratio)
    return 0


def _cmd_list(args) -> int:
    from .experiments import REGISTRY

    rows = [(e.name, f"notebooks/{e.notebook}.ipynb", e.summary) for e in REGISTRY.values()]
    widths = [max(len(r[i]) for r in rows) for i in range(2)]
    for name, nb, summary in rows:
        print(f"{name:<{widths[0]}}  {nb:<{widths[1]}}  {summary}")
    return 0


def _cmd_plan(args) -> int:
    from . import experiments

    names = list(experiments.REGISTRY) if args.experiment == "all" else [args.experiment]
    if args.experiment != "all" and args.experiment not in experiments.REGISTRY:
        raise UsageError(f"unknown experiment {args.experiment!r}; known: "
                         f"{', '.join(experiments.REGISTRY)} (or all)")
    _check_seeds(args.seeds)
    p = experiments.plan(names, args.profile, args.seeds, _existing_dir(args.data))

    def when(s):
        return "unknown" if s is None else "—" if not s else f"{s / 60:.0f} min" if s >= 60 else f"{s:.0f} s"

    rows = [("experiment", "runs", "cached", "to train", "training time")]
    rows += [(r["experiment"], str(r["runs"]), str(r["cached"]), str(r["to_train"]), when(r["estimate_s"]))
             for r in p["rows"]]
    t = p["total"]
    rows.append(("all (each run once)", str(t["runs"]), str(t["cached"]), str(t["to_train"]), when(t["estimate_s"])))
    widths = [max(len(r[i]) for r in rows) for i in range(5)]
    for r in rows:
        print(f"{r[0]:<{widths[0]}}  " + "  ".join(f"{c:>{w}}" for c, w in zip(r[1:], widths[1:])))
    print(f"(profile {p['profile']}; training time: summed over the runs still to train, from the "
          "runs of the same kind in runs.json; divide by --jobs for the wall time)")
    for r in p["rows"]:
        if r.get("diverged"):
            print(f"({r['experiment']}: {r['diverged']} more runs of its finished search diverged; "
                  "run does not train them again)")
    return 0


def _cmd_run(args) -> int:
    from . import experiments, provenance

    if args.experiment != "all" and args.experiment not in experiments.REGISTRY:
        raise UsageError(f"unknown experiment {args.experiment!r}; known: "
                         f"{', '.join(experiments.REGISTRY)} (or all)")
    _at_least_one("--jobs", args.jobs)
    _check_device(args.device)
    _check_seeds(args.seeds)
    if args.scheduler:
        _probe_scheduler(args.scheduler)
    if args.experiment == "all" or experiments.REGISTRY[args.experiment].trains:
        _writable_cache()
    out = _writable_dir(args.out)
    for p in provenance.remove_stale_tmp(out):
        log.warning("removed %s, left by a killed write", p)
    if args.experiment == "all":
        path = experiments.run_all(args.profile, args.seeds, out, jobs=args.jobs,
                                   scheduler=args.scheduler, device=args.device)
        summary = json.loads(path.read_text())["summary"]
        log.info("wrote every experiment and %s: %s runs (%s trained, %s cached), %.1f min", path,
                 summary["runs"], summary["trained"], summary["cached"], summary["wall_time_s"] / 60)
        return 0
    path = experiments.run_experiment(args.experiment, args.profile, args.seeds, out,
                                      jobs=args.jobs, scheduler=args.scheduler, device=args.device)
    log.info("wrote %s", path)
    return 0


def _cmd_check_data(args) -> int:
    from . import datafile, experiments

    if not Path(args.data).is_dir():
        raise UsageError(f"--data {args.data} is not a folder")
    problems = []
    for name in experiments.REGISTRY:
        try:
            experiments.load(name, args.data, profile=args.profile)
        except datafile.DataFileError as e:
            problems.append(str(e))
    optional = [n for n in datafile.OPTIONAL_FILES if os.path.lexists(Path(args.data) / f"{n}.json")]
    problems += datafile.check_all(args.data, (*datafile.REFERENCE_FILES, *optional))
    for p in problems:
        log.error("%s", p)
    return 2 if problems else 0


def _cmd_audit(args) -> int:
    from . import audit, datafile

    try:
        return audit.main(data_dir=args.data, as_json=args.json, strict=args.strict,
                          figures_dir=args.figures)
    except datafile.DataFileError as e:  # a refused file or a rule it stops: its sentence, as check-data
        log.error("%s", e)
        return 2


def _cmd_bench(args) -> int:
    from . import bench

    _at_least_one("--repeats", args.repeats)
    return bench.main(out_dir=args.out, repeats=args.repeats)


def parser() -> argparse.ArgumentParser:
    from .kinds import MODELS, REGULARISERS, TARGETS

    from . import __version__

    p = argparse.ArgumentParser(prog="uwm", description=(
        "UWM-JEPA reproduction: train runs, run experiments into data/, audit the paper's claims. "
        "Also `python -m uwm`."))
    p.add_argument("--version", action="version", version=f"uwm {__version__}")
    p.add_argument("-v", "--verbose", dest="log_verbose", action="store_true", help="more status on stderr")
    p.add_argument("-q", "--quiet", dest="log_quiet", action="store_true", help="errors only on stderr")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")

    t = sub.add_parser("train", help="train one model and write its record and checkpoint")
    t.add_argument("--model", default="uwm", help=f"one of {', '.join(MODELS)} (default uwm)")
    t.add_argument("--target", default="counterfactual", help=f"one of {', '.join(TARGETS)}")
    t.add_argument("--regulariser", default="ema_only", help=f"one of {', '.join(REGULARISERS)}")
    t.add_argument("--steps", type=int, default=5000, help="optimisation steps (default 5000)")
    t.add_argument("--batch", type=int, default=8, help="batch size (default 8)")
    t.add_argument("--lr", type=float, default=None,
                   help="learning rate (default: 3e-3 for uwm, 1e-3 supervised, else 3e-4)")
    t.add_argument("--seed", type=int, default=42, help="seed (default 42)")
    t.add_argument("--threads", type=int, default=1, help="torch threads (default 1)")
    t.add_argument("--out", required=True, help="folder for record.json and model.pt")
    t.add_argument("--device", default="cpu", choices=DEVICES, help="where to train (default cpu)")
    t.add_argument("--quiet", action="store_true", help="no progress bar")
    t.set_defaults(func=_cmd_train)

    ls = sub.add_parser("list", help="list the experiments known to `run`")
    ls.set_defaults(func=_cmd_list)

    r = sub.add_parser("run", help="run one experiment and write OUT/EXPERIMENT.json")
    r.add_argument("experiment", help="experiment name (see `list`), or all: every experiment, "
                   "training the union of their runs first (what `make data` does)")
    r.add_argument("--profile", default="paper", choices=["paper", "smoke"], help="budget (default paper)")
    r.add_argument("--seeds", type=int, nargs="+", help="override the experiment's seeds")
    r.add_argument("--out", default="data", help="output folder (default data)")
    r.add_argument("--jobs", type=int, default=1, help="parallel training processes (default 1)")
    r.add_argument("--scheduler", help="Dask scheduler address (tcp://host:port) to train on a cluster")
    r.add_argument("--device", default="cpu", choices=DEVICES,
                   help="where runs train (default cpu; evaluation always runs on the CPU)")
    r.set_defaults(func=_cmd_run)

    pl = sub.add_parser("plan", help="what `run` would train: runs planned, cached, still to train")
    pl.add_argument("experiment", help="experiment name (see `list`), or all")
    pl.add_argument("--profile", default="paper", choices=["paper", "smoke"], help="budget (default paper)")
    pl.add_argument("--seeds", type=int, nargs="+", help="override the experiment's seeds")
    pl.add_argument("--data", default="data", help="data folder holding the validation files (default data)")
    pl.set_defaults(func=_cmd_plan)

    c = sub.add_parser("check-data", help="validate every data file; one sentence per problem")
    c.add_argument("--data", default="data", help="data folder (default data)")
    c.add_argument("--profile", choices=["paper", "smoke"], default=None,
                   help="the profile every file must have (default: paper for the committed data/, "
                   "or $PROFILE; any elsewhere)")
    c.set_defaults(func=_cmd_check_data)

    a = sub.add_parser("audit", help="the claim audit: paper vs our data, claim by claim")
    a.add_argument("--data", default="data", help="data folder (default data)")
    a.add_argument("--figures", default=None, help="also write claims.md/json into this folder")
    a.add_argument("--json", action="store_true", help="print JSON instead of the table")
    a.add_argument("--strict", action="store_true", help="exit 1 when a claim is not reproduced")
    a.set_defaults(func=_cmd_audit)

    b = sub.add_parser("bench", help="ms per training step, UWM-JEPA vs LSTM-JEPA")
    b.add_argument("--out", default="data", help="folder for bench.json (default data)")
    b.add_argument("--repeats", type=int, default=5, help="interleaved repeats (default 5)")
    b.set_defaults(func=_cmd_bench)
    return p


def setup_logging(verbose: bool = False, quiet: bool = False) -> None:
    """Status lines on stderr, bare (no logger names): INFO by default."""
    level = logging.DEBUG if verbose else logging.WARNING if quiet else logging.INFO
    logging.basicConfig(level=level, format="%(message)s", stream=sys.stderr, force=True)
    # Libraries' own chatter stays out unless asked for.
    for name in ("matplotlib", "distributed", "papermill", "numexpr"):
        logging.getLogger(name).setLevel(logging.DEBUG if verbose else logging.WARNING)


def main(argv=None) -> int:
    logging.basicConfig(level=logging.WARNING, format="%(message)s")
    p = parser()
    args = p.parse_args(argv)
    setup_logging(args.log_verbose, args.log_quiet)
    try:
        return args.func(args)
    except UsageError as e:
        log.error("error: %s", e)
        return 2
    except BrokenPipeError:  # `python -m uwm audit | head`: the reader left, nothing to report
        sys.stderr.close()
        return 0
    except KeyboardInterrupt:
        log.error("interrupted; finished runs stay cached and are not retrained")
        return 130
    except Exception as e:  # a DataFileError or ValueError from bad input: one line
        from .datafile import DataFileError

        if isinstance(e, (DataFileError, ValueError, FileNotFoundError)):
            log.error("error: %s", e)
            return 2
        raise
