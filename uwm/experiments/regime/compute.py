"""Experiment `regime`: is our UWM-JEPA the same kind of model as the authors'? (notebook 11)

The authors' result files record, beside their claims, quantities that say what regime their
trained model lives in (`uwm.fingerprints`): a latent next to the maximally mixed state, of high
effective rank, a context latent that retrieves its own k = 1 target often, a teacher R² that
decays with the horizon (the numbers are computed from their files). This experiment

1. **fingerprints** the committed data's models (every universe of the multiverse, from
   `data/`, no training) against the authors' values (`data/authors/`);
2. **calibrates** the readings the paper leaves open against those fingerprints, on the
   validation seeds only, with an Optuna study (SQLite, under the run cache; the same machinery
   and the sampler of the LSTM-JEPA search, `uwm.experiments.lstm_tuning`, with its budget,
   `N_TRIALS`). The objective (`OBJECTIVE`) and the tolerance (`TOLERANCE`) were fixed in this file before any
   search run; neither contains a claim's statistic;
3. trains **today's default reading and the calibrated reading** on the reporting seeds, each as
   the action-free model of the blind rollout and as the counterfactual model of the action
   battery, and records every fingerprint per seed.

The calibrated reading never becomes the default: no rule committed before the search says it
should (`uwm.protocols.DEFAULT_RULES`).
"""
from __future__ import annotations

import csv
import json
import logging
import math
from dataclasses import replace

from ... import experiments as ex
from ... import fingerprints as fp
from ... import paths, protocols, runs, train
from ...profiles import VALIDATION_SEEDS
from ..blind_rollout import compute as blind

log = logging.getLogger(__name__)

REQUIRED = ("authors", "objective", "trials", "chosen", "rows", "committed", "validation_seeds")
SAMPLER_SEED = 20261217
N_STARTUP = 8
N_TRIALS = {"paper": 24, "smoke": 2}
"""Trials per profile; trial 0 is today's default reading. The paper profile's 24 equal the
LSTM-JEPA search's budget (`lstm_tuning.N_TRIALS`), each trial three validation seeds. The study
resumes from its SQLite file (a first session ran 6 trials; the next added the rest to the same
history: the sampler's seed is a function of the trial number, so the history is the same)."""

OBJECTIVE_FINGERPRINTS = ("purity_excess", "reduced_purity_excess", "effective_rank",
                          "hs30_relative", "retrieval_no_predictor_k1", "teacher_r2_retention")
"""The fingerprints the objective reads: none of them is a claim's statistic."""
OBJECTIVE = ("mean over the six fingerprints " + ", ".join(OBJECTIVE_FINGERPRINTS) +
             " of |log(ours / authors)|, ours the mean over the validation seeds of the "
             "action-free UWM-JEPA's value, each floored at FLOORS first; lower is closer")
FLOORS = {"purity_excess": 1e-7, "reduced_purity_excess": 1e-7, "effective_rank": 1.0,
          "hs30_relative": 1e-3, "retrieval_no_predictor_k1": None, "teacher_r2_retention": 0.01}
"""A floor keeps the logarithm defined: rounding for the purity excesses, a rank of one, chance
(1/candidates, `None` here) for retrieval, and 0.01 for a teacher R² that falls to zero or below."""
TOLERANCE = math.log(2.0)
"""Pre-registered: a reading reaches the authors' regime when every objective fingerprint is
within a factor 2 of the authors' value (|log ratio| ≤ log 2)."""

DEFAULT_READING = {"k_form": "exp", "k_init_scale": 0.5, "k_strength": 1.0, "head": "none",
                   "target_head": "online", "feature_scale": 8.0, "lr": train.UWM_LR,
                   "tau": 0.99, "tau_schedule": "constant",
                   "regulariser": "ema_only", "reg_weight": 0.1, "loss_norm": "none",
                   "probe": "standardised"}
"""Today's UWM-JEPA, trial 0 of the search. Without a searched weight decay each run keeps its
experiment's own: 0 for the action-free run (`blind_rollout.PASSIVE_WEIGHT_DECAY`), the default
for the counterfactual one."""
UWM_KEYS = protocols.READING_UWM_KEYS
SPACE = ("K(o) form ∈ {exp(A), weak exp(κA/√(1+‖A‖²))}, κ ∈ [0.01, 2] (log); K(o) init scale ∈ "
         "[1e-3, 0.5] (log); g_φ ∈ {none, mlp, linear, residual}; target head ∈ {online, EMA "
         "copy}; feature scale after the partial trace ∈ {1, 8, 64}; lr ∈ [1e-4, 3e-3] (log); "
         "τ ∈ {0.99, 0.996, 0.999, 0.9995}; τ schedule ∈ {constant, cosine}; weight decay ∈ "
         "{0, 1e-5, 1e-4}; regulariser ∈ {EMA only, VICReg, log-det} with weight ∈ [0.01, 1] "
         "(log); loss ∈ {raw, L2-normalised}; probe ∈ {standardised ridge, raw RidgeCV}")


def suggest(trial) -> dict:
    """One reading of the open choices (`SPACE`)."""
    p = {"k_form": trial.suggest_categorical("k_form", ["exp", "weak"]),
         "k_init_scale": trial.suggest_float("k_init_scale", 1e-3, 0.5, log=True),
         "head": trial.suggest_categorical("head", ["none", "mlp", "linear", "residual"]),
         "target_head": trial.suggest_categorical("target_head", ["online", "ema"]),
         "feature_scale": trial.suggest_categorical("feature_scale", [1.0, 8.0, 64.0]),
         "lr": trial.suggest_float("lr", 1e-4, 3e-3, log=True),
         "tau": trial.suggest_categorical("tau", [0.99, 0.996, 0.999, 0.9995]),
         "tau_schedule": trial.suggest_categorical("tau_schedule", ["constant", "cosine"]),
         "weight_decay": trial.suggest_categorical("weight_decay", [0.0, 1e-5, 1e-4]),
         "regulariser": trial.suggest_categorical("regulariser", ["ema_only", "ema_vicreg", "ema_logdet"]),
         "loss_norm": trial.suggest_categorical("loss_norm", ["none", "l2"]),
         "probe": trial.suggest_categorical("probe", ["standardised", "raw_cv"])}
    if p["k_form"] == "weak":
        p["k_strength"] = trial.suggest_float("k_strength", 0.01, 2.0, log=True)
    if p["regulariser"] != "ema_only":
        p["reg_weight"] = trial.suggest_float("reg_weight", 0.01, 1.0, log=True)
    return {**DEFAULT_READING, **p}


def config(prof, universe, reading: dict, target: str, seed: int):
    """The UWM-JEPA run of `reading`: the blind rollout's action-free run (target passive) or
    the action battery's counterfactual one, in `universe` (the default) otherwise."""
    base = blind.config(prof, universe, "uwm", seed) if target == "passive" else \
        ex.base_config(prof, universe, model="uwm", target=target, seed=seed)
    return protocols.apply_reading(base, reading)


def fingerprint(model, cfg, prof, reading: dict) -> dict:
    """Every fingerprint of one trained UWM-JEPA (`uwm.fingerprints`), under the reading's probe."""
    passive = cfg.target == "passive"
    out = {**fp.states(model, cfg.env, passive), **fp.generators(model), **fp.latents(model, cfg.env, prof)}
    if passive:
        ev = blind.evaluate_run(model, cfg.env, prof, reading["probe"])
        out.update(teacher_r2=ev["teacher_r2"], blind_r2=ev["blind_r2"],
                   retrieval=ev["retrieval"], retrieval_no_predictor=ev["retrieval_no_predictor"])
    else:
        out.update(fp.battery(model, cfg.env, prof))
    return out


def objective_values(f: dict) -> dict:
    """The six objective fingerprints of one fingerprint record (an action-free model's)."""
    t = f["teacher_r2"]
    return {"purity_excess": f["purity"] - 1 / 16, "reduced_purity_excess": f["reduced_purity"] - 1 / 8,
            "effective_rank": f["effective_rank"], "hs30_relative": f["hs_from_start_relative"][-1],
            "retrieval_no_predictor_k1": f["retrieval_no_predictor"]["1"],
            "teacher_r2_retention": t["20"] / t["1"] if t["1"] > 0 else 0.0}


def distance(ours: dict, authors: dict, chance: float) -> dict:
    """|log(ours / authors)| per objective fingerprint (after the floors), their mean, and
    whether every one is within the tolerance."""
    logs = {}
    for k in OBJECTIVE_FINGERPRINTS:
        floor = FLOORS[k] if FLOORS[k] is not None else chance
        logs[k] = abs(math.log(max(ours[k], floor) / max(authors[k], floor)))
    return {"log_ratio": logs, "objective": sum(logs.values()) / len(logs),
            "within_tolerance": all(v <= TOLERANCE for v in logs.values())}


# ------------------------------------------------------------------ the authors' fingerprints

def _authors_json(name: str) -> dict:
    return json.loads((paths.DATA / "authors" / f"{name}.json").read_text())


def authors_fingerprints() -> dict:
    """The authors' values of every fingerprint, from their result files in `data/authors/`
    (per seed where a file has seeds). Field names are the authors'; the commutator's
    convention is inferred in `uwm.authors`."""
    with open(paths.DATA / "authors" / "invariants.csv", newline="") as f:
        inv = [{k: float(v) for k, v in row.items()} for row in csv.DictReader(f)]
    dist = math.sqrt(inv[0]["purity"] - 1 / 16)  # ‖ρ − I/16‖_F² = tr ρ² − 1/16 (their states share it)
    dash = [r for r in _authors_json("multiseed_dashboard")["records"] if r["model"] == "uwm"]
    ret = [r for r in _authors_json("fairhorizon_retrieval")["rows"] if r["model"] == "uwm"]
    teach = _authors_json("retention_3panel")["agg"]["uwm"]["teacher"]
    ctrl = _authors_json("actionctrl_multiseed")["rows"]
    cf = _authors_json("multiseed_cf")["rows"]
    per_seed = []
    for r in cf:
        c = next(x for x in ctrl if int(x["seed"]) == int(r["seed"]))
        per_seed.append({"seed": int(r["seed"]), "h0_norm": r["h0_norm"], "h1_norm": r["h1_norm"],
                         "commutator_norm": c["comm_norm"], "commutator_ratio_authors": c["comm_relative"],
                         "commutator_ratio": c["comm_norm"] / (r["h0_norm"] * r["h1_norm"]),
                         "hs": {k: c[k] for k in ("correct", "reversed", "h1_zero", "wrong", "shuffled", "negated")}})
    for s in per_seed:
        s["hs_relative"] = {k: v / s["hs"]["correct"] for k, v in s["hs"].items()}
    mean = lambda xs: sum(xs) / len(xs)  # noqa: E731
    out = {"purity": inv[0]["purity"], "reduced_purity": inv[0]["reduced_purity"],
           "entropy": inv[0]["entropy"], "reduced_entropy": inv[0]["reduced_entropy"],
           "distance_to_mixed": dist, "hs_from_start": [r["hs_dist"] for r in inv],
           "hs_from_start_relative": [r["hs_dist"] / dist for r in inv],
           "effective_rank": mean([r["er"] for r in dash]),
           "pairwise_distance": mean([r["pd"] for r in dash]),
           "effective_rank_per_seed": {str(r["seed"]): r["er"] for r in dash},
           "retrieval": {str(k): mean([r[f"top1_k{k}"] for r in ret]) for k in blind.RETRIEVAL_HORIZONS},
           "retrieval_no_predictor": {str(k): mean([r[f"top1_noPred_k{k}"] for r in ret])
                                      for k in blind.RETRIEVAL_HORIZONS},
           "teacher_r2": {k: v[0] for k, v in teach.items()},
           "per_seed": per_seed,
           "sources": {"purity, entropy, HS from start": "invariants.csv (k = 0 … 30)",
                       "effective rank, spread": "multiseed_dashboard.json, model uwm (er, pd)",
                       "retrieval": "fairhorizon_retrieval.json, model uwm",
                       "teacher R²": "retention_3panel.json agg.uwm.teacher (mean)",
                       "norms, commutator": "multiseed_cf.json (h0_norm, h1_norm), "
                                            "actionctrl_multiseed.json (comm_norm, comm_relative)",
                       "battery": "actionctrl_multiseed.json (h1_zero is the base dynamics)"}}
    for k in ("h0_norm", "h1_norm", "commutator_ratio", "commutator_ratio_authors"):
        out[k] = mean([s[k] for s in per_seed])
    out["hs"] = {k: mean([s["hs"][k] for s in per_seed]) for k in per_seed[0]["hs"]}
    out["hs_relative"] = {k: mean([s["hs_relative"][k] for s in per_seed]) for k in per_seed[0]["hs"]}
    out["objective"] = {"purity_excess": out["purity"] - 1 / 16,
                        "reduced_purity_excess": out["reduced_purity"] - 1 / 8,
                        "effective_rank": out["effective_rank"],
                        "hs30_relative": out["hs_from_start_relative"][fp.ROLLOUT_STEPS],
                        "retrieval_no_predictor_k1": out["retrieval_no_predictor"]["1"],
                        "teacher_r2_retention": out["teacher_r2"]["20"] / out["teacher_r2"]["1"]}
    return out


# ------------------------------------------------------------------ the committed data's models

def committed_fingerprints(data_dir) -> list:
    """The fingerprints the committed data already hold, per universe and seed: today's default
    (the experiments' own files) and every universe of the multiverse. A row has the keys its
    files record; the state fingerprints need the trained models and are this experiment's own."""
    from pathlib import Path

    data_dir = Path(data_dir)
    rows = []

    def add(label, name, payload):
        if name == "blind_rollout":
            for r in payload["rows"]:
                t = r["teacher_r2"]
                rows.append({"universe": label, "model": r["model"], "seed": r["seed"], "source": name,
                             "teacher_r2": t, "retrieval": r["retrieval"],
                             "retrieval_no_predictor": r["retrieval_no_predictor"],
                             "teacher_r2_retention": t["20"] / t["1"] if t["1"] > 0 else 0.0})
        elif name == "action_binding":
            for r in payload["battery"]:
                if r["model"] == "uwm_cf":
                    hs = r["hs_distance"]
                    rows.append({"universe": label, "model": r["model"], "seed": r["seed"], "source": name,
                                 "hs": hs, "hs_relative": {c: v / hs["correct"] for c, v in hs.items()},
                                 "commutator_ratio": r["commutator_ratio"],
                                 "commutator_ratio_authors": r["commutator_ratio"] / 2})
        elif name == "collapse":
            for r in payload["rows"]:
                rows.append({"universe": label, "model": r["model"], "seed": r["seed"], "source": name,
                             "effective_rank": r["effective_rank"],
                             "pairwise_distance": r["pairwise_distance"]})
        elif name == "invariants":
            for r in payload["rows"]:
                if r["dtype"] == "complex128":
                    ps = r["per_step"]
                    rows.append({"universe": label, "model": "uwm_cf", "seed": r["seed"], "source": name,
                                 "purity": ps["purity"][0], "reduced_purity": ps["reduced_purity"][0],
                                 "hs30": ps["hs_from_start"][-1]})

    for name in ("invariants", "collapse", "blind_rollout", "action_binding"):
        path = data_dir / f"{name}.json"
        if path.exists():
            add("default", name, json.loads(path.read_text()))
    mv = data_dir / "multiverse.json"
    if mv.exists():
        for u in json.loads(mv.read_text())["universes"]:
            for name, payload in u["data"].items():
                add(u["label"], name, payload)
    return rows


# ------------------------------------------------------------------ the search


def _diverged(e: Exception) -> bool:
    """A run that diverged: its loss became NaN or infinite (`train.TrainingDiverged`), or it ended
    with a loss that was finite and a value of its record that was not (the last update made a
    weight NaN after the last loss was checked), so the run cache refused to write the record."""
    return isinstance(e, train.TrainingDiverged) or (isinstance(e, ValueError) and "not JSON compliant" in str(e))


def _train(cfgs: list, runner) -> list:
    """`runner.train_many`, with a diverged run as None instead of an exception (the search
    records the trial as diverged; it never drops it)."""
    try:
        return runner.train_many(cfgs)
    except Exception as e:
        if not _diverged(e):
            raise
        out = []
        for c in cfgs:
            try:
                out.extend(replace(runner, jobs=1).train_many([c]))
            except Exception as e1:
                if not _diverged(e1):
                    raise
                log.warning("regime: %s seed %d diverged: %s", runs.run_key(c), c.seed, e1)
                out.append(None)
        return out


def evaluate_trial(prof, seeds, runs, fingerprints, authors) -> dict:
    """A trial's objective from its runs' fingerprints, seed by seed; diverged at its first
    diverged run (None), the seeds before it kept."""
    per_seed = []
    for s, run, f in zip(seeds, runs, fingerprints):
        if run is None:
            return {"diverged": True, "per_seed": per_seed}
        per_seed.append({"seed": s, "final_loss": run[1]["final_loss"], **objective_values(f)})
    mean = {k: sum(r[k] for r in per_seed) / len(per_seed) for k in OBJECTIVE_FINGERPRINTS}
    return {"diverged": False, "per_seed": per_seed, "mean": mean,
            **distance(mean, authors["objective"], 1 / prof.n_candidates)}


FIRST_TRIAL = {**{k: v for k, v in DEFAULT_READING.items() if k not in ("k_strength", "reg_weight")},
               "weight_decay": blind.PASSIVE_WEIGHT_DECAY}
"""Trial 0 of the search: the package's default reading, at the action-free runs' weight decay."""


def search(prof, universe, seeds, runner, authors) -> dict:
    import optuna
    from optuna.trial import TrialState

    study, name = ex.optuna_study("regime", prof.name, "minimize")
    n_trials = N_TRIALS[prof.name]
    if not study.trials:
        study.enqueue_trial(FIRST_TRIAL)
    while True:
        done = [t for t in study.trials if t.state in (TrialState.COMPLETE, TrialState.FAIL)]
        if len(done) >= n_trials:
            break
        batch = [(t.number, suggest(optuna.trial.FixedTrial(t.params)))
                 for t in study.trials if t.state == TrialState.RUNNING]  # killed mid-trial
        while len(batch) < ex.SEARCH_BATCH and len(done) + len(batch) < n_trials:
            study.sampler = optuna.samplers.TPESampler(seed=SAMPLER_SEED + len(study.trials),
                                                       n_startup_trials=N_STARTUP)
            trial = study.ask()
            batch.append((trial.number, suggest(trial)))
        cfgs = [config(prof, universe, reading, "passive", s) for _, reading in batch for s in seeds]
        runs = _train(cfgs, runner)
        # the batch's fingerprints as units side by side (`map_units`); a diverged run has none
        readings = [reading for _, reading in batch for _ in seeds]
        alive = [i for i, run in enumerate(runs) if run is not None]
        found = ex.map_units(_regime_unit, [("fingerprint", cfgs[i], prof, readings[i], replace(runner, jobs=1))
                                            for i in alive], runner.jobs)
        fingerprints = [None] * len(runs)
        for i, f in zip(alive, found):
            fingerprints[i] = f
        for i, (n, reading) in enumerate(batch):
            sl = slice(i * len(seeds), (i + 1) * len(seeds))
            res = evaluate_trial(prof, seeds, runs[sl], fingerprints[sl], authors)
            tid = study.trials[n]._trial_id
            study._storage.set_trial_user_attr(tid, "reading", reading)
            study._storage.set_trial_user_attr(tid, "result", res)
            if res["diverged"]:
                study.tell(n, state=TrialState.FAIL)
                log.info("regime: trial %d of %d diverged", n + 1, n_trials)
            else:
                study.tell(n, res["objective"])
                log.info("regime: trial %d of %d: objective %.3f", n + 1, n_trials, res["objective"])
    trials = [{"number": t.number, "state": t.state.name, "params": t.params, "value": t.value,
               "reading": t.user_attrs.get("reading"), **t.user_attrs.get("result", {})}
              for t in study.trials if t.state in (TrialState.COMPLETE, TrialState.FAIL)]
    return {"study": name, "trials": trials}


UNIVERSE_EXPERIMENTS = ("context_probe", "blind_rollout", "action_binding")
"""What the calibrated universe recomputes: the multiverse's experiments (`multiverse.EXPERIMENTS`,
tested equal), so the audit applies every mapped claim's rule there as in any universe."""
SMOKE_UNIVERSE_SEEDS = 1
"""The smoke profile computes the calibrated universe on its first seed only: it proves the code runs."""


def calibrated_universe(default: protocols.Universe, reading: dict) -> protocols.Universe:
    """The universe `regime=calibrated`: the default universe with the reading's UWM-JEPA settings
    and its probe (an evaluation axis, so it appears in the label too)."""
    return replace(default, regime="calibrated", probe=reading["probe"],
                   protocol_rows=False).with_resolved(reading=reading)


def _universe_plans(prof, seeds, u) -> list:
    return list(dict.fromkeys(c for name in UNIVERSE_EXPERIMENTS
                              for c in ex.REGISTRY[name].load_module().configs(prof, seeds, u)))


UNIVERSE_EXPERIMENTS_LONGEST_FIRST = ("blind_rollout", "action_binding", "context_probe")
"""`UNIVERSE_EXPERIMENTS` in the order their units are handed out (tested to be the same set)."""


def universe_record(default: protocols.Universe, u: protocols.Universe, seeds: list, data: dict) -> dict:
    """The claims' experiments' data (`UNIVERSE_EXPERIMENTS`) in the calibrated universe `u` on
    `seeds`, as the multiverse records a universe; the audit adds it to every claim's `holds_in`."""
    return {"label": u.label(default), "choices": u.choices(), "default": default.choices(), "differs": u.differs(default),
            "seeds": list(seeds), "data": data}


def _regime_unit(kind: str, *args):
    """One unit of the regime's evaluation (`experiments.map_units`): a trained run's
    fingerprints, or one experiment of the calibrated universe. Its runs are in the cache."""
    if kind == "fingerprint":
        cfg, prof, reading, runner = args
        found = runs.load_cached((runner.cache or runs.cache_dir()) / runs.run_key(cfg))
        if found is None:
            raise RuntimeError(f"run {runs.run_key(cfg)} is not in the run cache: the regime trains "
                               f"every run it fingerprints before it fingerprints any")
        return fingerprint(found[0], cfg, prof, reading)
    name, prof, seeds, u, runner, data_dir = args
    return ex.REGISTRY[name].load_module().compute(prof, seeds, u, runner, data_dir)


def all_configs(prof, data: dict, universe) -> list:
    """Every run of the exported search and of the two readings (for `data/runs.json`)."""
    search = [config(prof, universe, t["reading"], "passive", s) for t in data["trials"]
              for s in data["validation_seeds"]]
    readings = {"default": DEFAULT_READING, "calibrated": data["chosen"]["reading"]}
    out = search + [config(prof, universe, readings[r["reading"]],
                           "passive" if r["model"] == "uwm" else "counterfactual", r["seed"])
                    for r in data["rows"]]
    if "universe" in data:
        u = calibrated_universe(universe, data["chosen"]["reading"])
        out += _universe_plans(prof, data["universe"]["seeds"], u)
    return list(dict.fromkeys(out))


def study_configs(prof, universe) -> tuple[list, list] | None:
    """(runs, diverged): every run `compute` uses with this code version's finished search in
    the run cache (its trials', then the two readings' and the calibrated universe's, on the
    profile's seeds), read from the study as `all_configs` reads them from the data file, and
    those of its diverged trials that left no record. None when the cache holds no finished
    study of this code: `experiments.plan` then reads the data file. Writes nothing."""
    import optuna
    from optuna.trial import TrialState

    db, name = ex.study_file("regime"), ex.study_name("regime", prof.name)
    if not db.exists():
        return None
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    storage = f"sqlite:///{db}"
    if name not in optuna.study.get_all_study_names(storage=storage):
        return None
    trials = [t for t in optuna.load_study(study_name=name, storage=storage).trials
              if t.state in (TrialState.COMPLETE, TrialState.FAIL)]
    if len(trials) < N_TRIALS[prof.name]:
        return None  # a search still running: its later trials are not known yet
    trials = [{"number": t.number, "reading": t.user_attrs["reading"], **t.user_attrs["result"]} for t in trials]
    seeds = list(prof.seeds)
    data = {"trials": trials, "validation_seeds": _validation_seeds(prof), "chosen": _best(trials),
            "rows": [{"reading": r, "model": m, "seed": s} for r in ("default", "calibrated")
                     for m in ("uwm", "uwm_cf") for s in seeds],
            "universe": {"seeds": _universe_seeds(prof, seeds)}}
    diverged = [config(prof, universe, t["reading"], "passive", s) for t in trials if t["diverged"]
                for s in data["validation_seeds"]]
    return all_configs(prof, data, universe), [c for c in diverged if not runs.is_cached(c)]


def _universe_seeds(prof, seeds: list) -> list:
    return seeds if prof.name == "paper" else seeds[:SMOKE_UNIVERSE_SEEDS]


def _best(trials: list[dict]) -> dict:
    """The chosen trial: the lowest objective among those that did not diverge (the earlier on a tie)."""
    return min((t for t in trials if not t["diverged"]), key=lambda t: (t["objective"], t["number"]))


def _validation_seeds(prof) -> list:
    return list(VALIDATION_SEEDS if prof.name == "paper" else VALIDATION_SEEDS[:1])  # smoke: proves it runs


def configs(prof, seeds, universe) -> list:
    """The first batch of a search not run yet: trial 0, the default reading, on the validation
    seeds (the search asks for the rest as it goes; `all_configs` lists them from its data file)."""
    import optuna

    reading = suggest(optuna.trial.FixedTrial(FIRST_TRIAL))
    return [config(prof, universe, reading, "passive", s) for s in _validation_seeds(prof)]


def compute(prof, seeds, universe, runner, data_dir) -> dict:
    import optuna

    seeds = list(seeds or prof.seeds)
    validation = _validation_seeds(prof)
    if set(seeds) & set(validation):
        raise ValueError("the regime's reporting seeds must be disjoint from the validation seeds")
    authors = authors_fingerprints()
    found = search(prof, universe, validation, runner, authors)
    trials = found["trials"]
    best = _best(trials)
    readings = {"default": DEFAULT_READING, "calibrated": best["reading"]}
    cfgs = [(name, target, config(prof, universe, r, target, s)) for name, r in readings.items()
            for target in ("passive", "counterfactual") for s in seeds]
    runs = runner.train_many([c for *_, c in cfgs])
    useeds = _universe_seeds(prof, seeds)
    u = calibrated_universe(universe, best["reading"])
    runner.train_many(_universe_plans(prof, useeds, u))  # one call: the planner stacks what it can
    # Every fingerprint and each of the calibrated universe's experiments is a unit of its own,
    # side by side on the jobs this stage has (the blind rollout, the longest, first)
    lone = replace(runner, jobs=1)
    units = [("universe", name, prof, useeds, u, lone, data_dir) for name in UNIVERSE_EXPERIMENTS_LONGEST_FIRST]
    units += [("fingerprint", cfg, prof, readings[name], lone) for name, _, cfg in cfgs]
    done = ex.map_units(_regime_unit, units, runner.jobs)
    data = dict(zip(UNIVERSE_EXPERIMENTS_LONGEST_FIRST, done[:len(UNIVERSE_EXPERIMENTS)]))
    rows = []
    for (name, target, cfg), (_, rec), f in zip(cfgs, runs, done[len(UNIVERSE_EXPERIMENTS):]):
        row = {"reading": name, "model": "uwm" if target == "passive" else "uwm_cf", "seed": cfg.seed,
               "final_loss": rec["final_loss"], **f}
        if target == "passive":
            row["objective"] = objective_values(f)
        rows.append(row)
    summary = {}
    for name in readings:
        obj = [r["objective"] for r in rows if r["reading"] == name and "objective" in r]
        mean = {k: sum(o[k] for o in obj) / len(obj) for k in OBJECTIVE_FINGERPRINTS}
        summary[name] = {"mean": mean, **distance(mean, authors["objective"], 1 / prof.n_candidates)}
    calibrated = universe_record(universe, u, useeds, {name: data[name] for name in UNIVERSE_EXPERIMENTS})
    return {"config": {"objective": OBJECTIVE, "objective_fingerprints": list(OBJECTIVE_FINGERPRINTS),
                       "floors": {k: (v if v is not None else "chance") for k, v in FLOORS.items()},
                       "tolerance": "every objective fingerprint within a factor 2 of the authors' "
                                    "(|log ratio| ≤ log 2)",
                       "space": SPACE, "n_trials": N_TRIALS[prof.name], "study": found["study"],
                       "sampler": f"TPE (optuna {optuna.__version__}), seed {SAMPLER_SEED} + trial "
                                  f"number, {N_STARTUP} random start-up trials, no pruning",
                       "default_reading": DEFAULT_READING,
                       "train": config(prof, universe, DEFAULT_READING, "passive", seeds[0]).to_dict(),
                       "n_states": fp.N_STATES, "rollout_steps": fp.ROLLOUT_STEPS,
                       "n_candidates": prof.n_candidates},
            "seeds": seeds, "validation_seeds": validation,
            "authors": authors, "objective": {"authors": authors["objective"], **summary},
            "trials": trials,
            "chosen": {"trial": best["number"], "reading": best["reading"],
                       "objective": best["objective"], "within_tolerance": best["within_tolerance"],
                       "default_objective": trials[0].get("objective")},
            "rows": rows, "universe": calibrated,
            "committed": committed_fingerprints(data_dir)}
