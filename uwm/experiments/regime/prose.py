"""Experiment `regime` (notebook 11): its generated prose and table captions (every number from
the data)."""
from __future__ import annotations

import math

from ... import numbers, schemas
from ... import prose as shared
from ...prose import bullets, profile_note, show_table  # noqa: F401  (the notebook's shared cells)
from . import plots

CAPTIONS = {
    "ours_table_regime": "Regime fingerprints (not claims): the authors' values from their result files "
                         "(data/authors/), and ours for today's default reading and the calibrated reading, "
                         "mean ± std over {seeds}. State rows are read on held-out context states of the "
                         "action-free UWM-JEPA, the rollout, generator and battery rows on the "
                         "counterfactual one.",
    "ours_table_regime_seeds": "The objective's fingerprints per reading and seed, beside the authors' mean.",
    "ours_table_regime_committed": "Fingerprints the committed data already record, per universe (mean over its "
                                   "seeds): the experiments of today's default universe, then every universe of "
                                   "the multiverse. Purity and HS from start come from the invariants experiment "
                                   "(counterfactual model), rank from the collapse dashboard (teacher-forced), "
                                   "retrieval and teacher R² from the blind rollout (action-free).",
    "ours_table_regime_search": "Every trial of the calibration search, on the validation seeds: the reading, "
                                "the objective (mean |log(ours / authors)| over the six objective fingerprints) "
                                "and whether every one is within the pre-registered factor 2. Trial 0 is "
                                "today's default reading.",
}


caption = shared.captioner(CAPTIONS, plots)


def _fmt(x) -> str:
    return numbers.fmt(x)


@schemas.guarded
def search_reading(data: dict) -> str:
    """What the search found: the best reading, its distance, the tolerance, and the
    fingerprints no tried reading brings within it."""
    chosen, trials = data["chosen"], [t for t in data["trials"] if not t["diverged"]]
    tol = math.log(2.0)
    n_div = sum(t["diverged"] for t in data["trials"])
    lines = [f"{len(data['trials'])} trials on validation seeds "
             f"{', '.join(map(str, data['validation_seeds']))}"
             + (f", {n_div} of them diverged (recorded as failed trials)" if n_div else "") + ".",
             f"Today's default reading (trial 0) has objective {_fmt(chosen['default_objective'])}; the best, "
             f"trial {chosen['trial']}, has {_fmt(chosen['objective'])}, and it is "
             + ("**within** the factor-2 tolerance on every objective fingerprint."
                if chosen["within_tolerance"] else "**not** within the factor-2 tolerance on every objective "
                                                   "fingerprint.")]
    never = [k for k in data["config"]["objective_fingerprints"]
             if min(t["log_ratio"][k] for t in trials) > tol]
    reached = [k for k in data["config"]["objective_fingerprints"] if k not in never]
    if never:
        lines.append("No tried reading brings these within a factor 2: "
                     + ", ".join(f"`{k}` (closest {_fmt(math.exp(min(t['log_ratio'][k] for t in trials)))}×)"
                                 for k in never) + ".")
    if reached:
        lines.append("Some tried reading brings these within a factor 2 (not necessarily together): "
                     + ", ".join(f"`{k}`" for k in reached) + ".")
    return bullets(lines)


@schemas.guarded
def reporting_reading(data: dict) -> str:
    """Both readings on the reporting seeds: the objective's distance and each fingerprint's ratio."""
    obj = data["objective"]
    lines = []
    for name in plots.readings(data):
        o = obj[name]
        worst = max(o["log_ratio"], key=o["log_ratio"].get)
        lines.append(f"The {name} reading on the reporting seeds: objective {_fmt(o['objective'])}, "
                     + ("every objective fingerprint within a factor 2" if o["within_tolerance"] else
                        f"farthest `{worst}`, {_fmt(math.exp(o['log_ratio'][worst]))}× from the authors'")
                     + "; ratios ours / authors: "
                     + ", ".join(f"`{k}` {_fmt(o['mean'][k] / data['objective']['authors'][k])}"
                                 for k in data["config"]["objective_fingerprints"]) + ".")
    return bullets(lines)


@schemas.guarded
def chosen_reading(data: dict) -> str:
    """The calibrated reading, every setting, as a list."""
    r = data["chosen"]["reading"]
    return bullets([f"`{k}` = {v}" for k, v in r.items()])
