"""Experiment `lstm_tuning`: an equal, recorded tuning budget for the vector JEPAs (notebook 02).

Our LSTM-JEPA collapses where the authors' did not, while UWM-JEPA's recipe was chosen from
many tried settings. So the vector protocol gets a search of its own, with Optuna:

- **search space** (`SPACE`): everything that keeps the architecture's parameter count within
  the 15 % match: learning rate and warm-up, EMA τ and its schedule, loss form, the
  anti-collapse term (none / VICReg / Barlow), where it acts and its weight, the heads'
  LayerNorm and nonlinearity, weight decay and gradient clipping;
- **budget** (`N_TRIALS`): at least the number of UWM-JEPA settings the package's code and
  notebooks record trying (`UWM_SETTINGS_TRIED`); trial 0 is the authors' recorded recipe;
- **objective** (`OBJECTIVE`, fixed before the search): the collapse dashboard's held-out probe
  R² of the LSTM-JEPA (teacher target), mean over the validation seeds, a seed the collapse rule
  marks collapsed counting 0. Never a reporting seed, never a paper number;
- **sampler**: TPE, no pruning. Trials are asked `ex.SEARCH_BATCH` at a time, whatever the
  number of jobs, and each batch is trained together (`runs.train_many`, which stacks its runs
  into ensembles over settings), and the sampler is re-seeded from the trial number, so the
  search is a function of its own history: the same on any number of jobs, and a search
  killed and started again (the SQLite study under the run cache resumes; a trial left
  RUNNING is evaluated again from the run cache) asks the same trials.

The chosen recipe ("tuned") becomes the vector protocol of the default universe when it beats
the authors' recipe on the objective (`uwm.protocols`); both are mapped by the multiverse.
"""
from __future__ import annotations

import logging

from ... import experiments as ex
from ... import protocols
from ...profiles import REPORTING_SEEDS, VALIDATION_SEEDS
from ..collapse import compute as collapse

log = logging.getLogger(__name__)

REQUIRED = ("trials", "chosen", "validation_seeds", "reporting_seeds")
SAMPLER_SEED = 20261215
N_STARTUP = 8
"""Random trials before TPE models the objective."""

UWM_SETTINGS_TRIED = {
    "learning rate": ["3e-4", "1e-3", "3e-3"],
    "projection head g_φ": ["none", "mlp", "linear", "residual"],
    "target head": ["online", "ema"],
    "generator initialisation": ["0.01", "0.1"],
    "H1 initialisation / weight decay (teacher)": ["0.01 / 1e-5", "0.0003 / 1e-3"],
    "anti-collapse regulariser": ["none", "contrastive", "ema_only", "ema_vicreg", "ema_barlow",
                                  "ema_logdet"],
    "K(o) parametrisation": ["I + noise", "exp(A_o)"],
}
"""The UWM-JEPA settings this package records trying (model.py's docstrings, notebook 05's
protocol rows, notebook 02's sweep, docs/protocol.md §8): 21 in all."""

N_TRIALS = {"paper": 24, "smoke": 3}
"""Trials per profile: the paper profile's 24 exceed the 21 UWM-JEPA settings."""

OBJECTIVE = ("mean over the validation seeds of the collapse dashboard's held-out probe R² "
             "(hidden velocity v_t, 1000 held-out contexts) of the LSTM-JEPA, teacher target; "
             "a seed marked collapsed by the dashboard's rule (R² < 0.05 or effective rank < 2) "
             "counts 0")

AUTHORS = {"lr": 3e-4, "warmup": 0, "tau": 0.99, "tau_schedule": "constant", "loss_norm": "none",
           "regulariser": "ema_only", "reg_on": "default", "reg_weight": 0.1,
           "head_norm": "none", "head_act": "gelu", "weight_decay": 1e-5, "grad_clip": 0.0}
"""The authors' recorded recipe (docs/protocol.md §2), trial 0 of every search."""


def suggest(trial) -> dict:
    """The search space (`SPACE`): one recipe, as TrainConfig / VectorConfig overrides."""
    p = {"lr": trial.suggest_float("lr", 1e-4, 3e-3, log=True),
         "warmup": trial.suggest_categorical("warmup", [0, 250, 1000]),
         "tau": trial.suggest_categorical("tau", [0.9, 0.99, 0.996, 0.999]),
         "tau_schedule": trial.suggest_categorical("tau_schedule", ["constant", "cosine"]),
         "loss_norm": trial.suggest_categorical("loss_norm", ["none", "l2"]),
         "regulariser": trial.suggest_categorical("regulariser", ["ema_only", "ema_vicreg", "ema_barlow"]),
         "head_norm": trial.suggest_categorical("head_norm", ["none", "layernorm"]),
         "head_act": trial.suggest_categorical("head_act", ["gelu", "relu"]),
         "weight_decay": trial.suggest_categorical("weight_decay", [0.0, 1e-5, 1e-4]),
         "grad_clip": trial.suggest_categorical("grad_clip", [0.0, 1.0])}
    if p["regulariser"] != "ema_only":  # where the anti-collapse term acts, and how strongly
        p["reg_on"] = trial.suggest_categorical("reg_on", ["default", "latent", "projection"])
        p["reg_weight"] = trial.suggest_float("reg_weight", 0.01, 10.0, log=True)
    return {**AUTHORS, **p}


SPACE = ("lr ∈ [1e-4, 3e-3] (log); warmup ∈ {0, 250, 1000}; τ ∈ {0.9, 0.99, 0.996, 0.999}; "
         "τ schedule ∈ {constant, cosine → 1}; loss ∈ {raw, L2-normalised}; anti-collapse ∈ "
         "{none, VICReg, Barlow} and, with one, where ∈ {default, latent, projection} and weight "
         "∈ [0.01, 10] (log); heads' LayerNorm ∈ {none, layernorm}; nonlinearity ∈ {GELU, ReLU}; "
         "weight decay ∈ {0, 1e-5, 1e-4}; gradient clipping ∈ {none, norm 1}")


def trial_configs(prof, recipe: dict, seeds) -> list:
    """One trial's runs: the dashboard's LSTM-JEPA in the search's universe, with `recipe`."""
    base = [ex.base_config(prof, BASE, model="lstm", seed=s, **collapse.DEFAULT) for s in seeds]
    return [protocols.with_recipe(c, recipe) for c in base]


def configs(prof, seeds, universe) -> list:
    """The first batch of a search not run yet: trial 0, the authors' recipe (the search asks
    for the rest as it goes; `all_configs` lists them from its data file)."""
    return trial_configs(prof, AUTHORS, list(seeds or VALIDATION_SEEDS))


def all_configs(prof, data: dict, universe=None) -> list:
    """Every run of the exported study (for `data/runs.json`)."""
    return [c for t in data["trials"] for c in trial_configs(prof, t["recipe"], data["validation_seeds"])]


BASE = protocols.Universe(vector_protocol="authors")
"""The universe the search runs in: every other axis at the text's reading."""


def evaluate(prof, cfgs, runs) -> tuple[float, list]:
    per_seed = []
    for cfg, (model, rec) in zip(cfgs, runs):
        d = collapse.diagnose(model, cfg.env, prof, BASE)  # the probes of the search's universe
        per_seed.append({"seed": cfg.seed, "final_loss": rec["final_loss"], **d})
    score = sum(0.0 if r["collapsed"] else r["probe_r2"] for r in per_seed) / len(per_seed)
    return score, per_seed


def compute(prof, seeds, universe, runner, data_dir) -> dict:
    import optuna
    from optuna.trial import TrialState

    seeds = list(seeds or VALIDATION_SEEDS)
    if set(seeds) & set(REPORTING_SEEDS):
        raise ValueError("the tuning must run on validation seeds, disjoint from the reporting seeds")
    study, name = ex.optuna_study("lstm_tuning", prof.name, "maximize")
    n_trials = N_TRIALS[prof.name]
    if not study.trials:
        study.enqueue_trial({k: AUTHORS[k] for k in ("lr", "warmup", "tau", "tau_schedule", "loss_norm",
                                                     "regulariser", "head_norm", "head_act",
                                                     "weight_decay", "grad_clip")})
    while True:
        done = [t for t in study.trials if t.state == TrialState.COMPLETE]
        pending = [t for t in study.trials if t.state in (TrialState.RUNNING, TrialState.WAITING)]
        if len(done) >= n_trials and not pending:
            break
        batch = []
        for t in pending:  # killed mid-trial, or enqueued: evaluate again (the cache has the runs)
            if t.state == TrialState.RUNNING:
                batch.append((t.number, suggest(optuna.trial.FixedTrial(t.params))))
        while len(batch) < ex.SEARCH_BATCH and len(done) + len(batch) < n_trials:
            study.sampler = optuna.samplers.TPESampler(seed=SAMPLER_SEED + len(study.trials),
                                                       n_startup_trials=N_STARTUP)
            trial = study.ask()
            batch.append((trial.number, suggest(trial)))
        if not batch:
            break
        cfgs = {n: trial_configs(prof, recipe, seeds) for n, recipe in batch}
        runs = runner.train_many([c for cs in cfgs.values() for c in cs])
        for i, (n, recipe) in enumerate(batch):
            score, per_seed = evaluate(prof, cfgs[n], runs[i * len(seeds):(i + 1) * len(seeds)])
            study._storage.set_trial_user_attr(study.trials[n]._trial_id, "per_seed", per_seed)
            study._storage.set_trial_user_attr(study.trials[n]._trial_id, "recipe", recipe)
            study.tell(n, score)
            log.info("lstm_tuning: trial %d of %d: objective %.3f", n + 1, n_trials, score)
    return export(study, prof, seeds)


def export(study, prof, seeds) -> dict:
    """The study as a data file: every trial's parameters, recipe, objective and per-seed
    diagnostics, the parameter importances, and the choice."""
    import optuna
    from optuna.trial import TrialState

    trials = [{"number": t.number, "state": t.state.name, "params": t.params, "value": t.value,
               "recipe": t.user_attrs.get("recipe"), "per_seed": t.user_attrs.get("per_seed", [])}
              for t in study.trials if t.state == TrialState.COMPLETE]
    authors = trials[0]
    best = max(trials, key=lambda t: (t["value"], -t["number"]))
    tuned = best["value"] > authors["value"]
    try:
        importances = optuna.importance.get_param_importances(
            study, evaluator=optuna.importance.FanovaImportanceEvaluator(seed=SAMPLER_SEED))
    except (RuntimeError, ValueError) as e:  # too few trials to fit: recorded, not hidden
        importances = {"unavailable": str(e)}
    rows = [{"trial": t["number"], "seed": r["seed"], **{k: v for k, v in r.items() if k != "seed"}}
            for t in trials for r in t["per_seed"]]
    return {"config": {"objective": OBJECTIVE, "space": SPACE, "n_trials": N_TRIALS[prof.name],
                       "sampler": f"TPE (optuna {optuna.__version__}), seed {SAMPLER_SEED} + trial "
                                  f"number, {N_STARTUP} random start-up trials, no pruning",
                       "uwm_settings_tried": UWM_SETTINGS_TRIED,
                       "uwm_settings_count": sum(map(len, UWM_SETTINGS_TRIED.values())),
                       "authors_recipe": AUTHORS, "study": study.study_name,
                       "train": trial_configs(prof, AUTHORS, seeds[:1])[0].to_dict()},
            "seeds": seeds, "validation_seeds": seeds, "reporting_seeds": list(REPORTING_SEEDS),
            "trials": trials, "rows": rows,
            "importances": {k: float(v) for k, v in importances.items()} if "unavailable" not in importances else importances,
            "chosen": {"protocol": "tuned" if tuned else "authors", "trial": best["number"],
                       "overrides": best["recipe"] if tuned else AUTHORS, "objective": best["value"],
                       "authors_objective": authors["value"]}}
