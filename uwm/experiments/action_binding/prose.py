"""Experiment 05 · action binding: its generated prose and table captions (every number from the data)."""
from __future__ import annotations

import math

from ... import authors
from ... import numbers, schemas, style
from ... import plots as P
from ... import prose as shared
from ...prose import bullets, mean, pm, profile_note
from ...prose import probe_note, show_table  # noqa: F401  (the notebook's shared cells)
from . import plots


# ============================================================================ 05 action binding

CAPTIONS = {
    "table1_action_controls": "Action perturbation controls: HS distance of the final predicted state to "
                              "the correct counterfactual target, mean ± std over {seeds}, and the "
                              "commutator ratio.",
    "table2_indicator": "Hidden-velocity indicator accuracy, mean ± std over {seeds}: the readout on "
                        "target latents, then on blind rollouts under each action condition.",
    "table_indicator_all": "Indicator accuracy of every model and protocol variant in the data (variants "
                           "trained on fewer seeds say so in the seeds column), mean ± std over seeds.",
    "table_indicator_diagnostics": "Indicator diagnostics per model and condition: predicted-class counts "
                                   "per seed, mean |logit margin|, mean latent distance predicted ↔ "
                                   "target, true class counts and majority accuracy.",
    "table_target_latents": "Is the encoder alive? Readout accuracy on each model's own target latents, "
                            "their effective rank and spread, mean ± std over {seeds}.",
    "table_task_diagnostics": "The task with the simulator as oracle: share of indicator labels that "
                              "change sign under each action perturbation, class balance and the "
                              "last-observed-token baseline.",
    "fig2_action_binding": "Action-binding evidence. A: ‖H1‖/‖H0‖ at the end of training per protocol, on a "
                           "log axis (the paper's teacher-forced value and ours both visible); B: HS distance "
                           "of the final predicted state to the counterfactual target per test-time condition, "
                           "log axis, seeds joined by thin lines; C: indicator accuracy on v(t+K) > 0 per "
                           "condition, dashed: the majority class. " + style.CAPTION_MEAN + " "
                           + style.CAPTION_PAPER + " " + style.CAPTION_MODELS,
    "ours_fig_ratio_curves": "‖H1‖/‖H0‖ over training, log axis as in Fig. 2A: one thin line per seed, the main "
                             "protocol of each family in UWM-JEPA's colour, its variants in greys and line styles; "
                             + style.CAPTION_PAPER.lower()[0] + style.CAPTION_PAPER[1:] + " Drawn at the end "
                             "of training.",
}
"""The captions of this experiment's tables and figures, by file name (`caption`)."""


caption = shared.captioner(CAPTIONS, plots)


@schemas.guarded
def action_ratio(data: dict) -> str:
    groups = P.group_by(data["rows"], "protocol")
    out = [f"{plots.protocol_label(data, p, sep=', ')}: ‖H1‖/‖H0‖ = "
           f"{pm([r.get('h1_h0_ratio') for r in groups[p]])} over {len(groups[p])} seeds "
           f"(H1 init scale {groups[p][0].get('h1_init_scale', '?')}, weight decay "
           f"{groups[p][0].get('weight_decay', '?')})." for p in plots.protocols(data)]
    if "teacher" in groups and "counterfactual" in groups:
        tf = mean([r.get("h1_h0_ratio") for r in groups["teacher"]])
        cf = mean([r.get("h1_h0_ratio") for r in groups["counterfactual"]])
        out.append(f"Counterfactual / teacher-forced ratio of the means: {cf / tf:.2f}." if tf else "")
    return bullets(out)


@schemas.guarded
def action_battery(data: dict) -> str:
    groups = P.group_by(data.get("battery", []), "model")
    conds = plots.battery_conditions(data)
    out = []
    for m in P.preferred_order(groups):
        means = {c: mean([P.lookup(r, "hs_distance", c) for r in groups[m]]) for c in conds}
        order = sorted((c for c in conds if not math.isnan(means[c])), key=means.get)
        if not order:
            continue
        smallest = "are" if order[0] == "correct" else "are not"
        out.append(f"{P.label(m)}: conditions from nearest to farthest: "
                   + " < ".join(P.cond_label(c) for c in order)
                   + f"; correct actions {smallest} the nearest (correct {means.get('correct', math.nan):.4f}, "
                   f"range {means[order[0]]:.4f}–{means[order[-1]]:.4f}); " + _commutator(groups[m]) + ".")
    return bullets(out) or "The data hold no action-control battery."


def _commutator(rows: list[dict]) -> str:
    """The commutator of `rows` in both conventions: ours, ‖[H0,H1]‖/(‖H0‖‖H1‖), and the authors'
    (their records' comm_relative, which the paper's value is), with the factor their records
    imply (`uwm.authors.commutator_scale`; protocol §4)."""
    ratios = [r.get("commutator_ratio") for r in rows]
    text = f"commutator ratio ‖[H0,H1]‖/(‖H0‖‖H1‖) {pm(ratios, 2)}"
    try:
        n = authors.commutator_scale()
    except (OSError, KeyError, LookupError, ValueError):  # no records: our convention only
        return text
    theirs = [None if not isinstance(v, (int, float)) else v / n for v in ratios]
    return text + f", ‖[H0,H1]‖/({n}‖H0‖‖H1‖) {pm(theirs, 2)} in the authors' convention"


def _ordering(means: dict, chain) -> str:
    chain = [c for c in chain if c in means and not math.isnan(means[c])]
    ok = all(means[a] > means[b] for a, b in zip(chain, chain[1:]))
    return (" > ".join(P.cond_label(c) for c in chain) + (": holds" if ok else ": does not hold"))


@schemas.guarded
def action_indicator(data: dict) -> str:
    groups = P.group_by(data.get("indicator", []), "model")
    conds = plots.indicator_columns(data)[1:]
    out = []
    for m in plots.main_models(data):
        rs = groups[m]
        means = {c: mean([P.lookup(r, "conditions", c, "accuracy") for r in rs]) for c in conds}
        line = (f"{P.label(m)}: " + ", ".join(f"{P.cond_label(c)} {pm([P.lookup(r, 'conditions', c, 'accuracy') for r in rs])}"
                                              for c in conds) + ".")
        if "correct" in means and "wrong" in means:
            diff = [numbers.number(P.lookup(r, "conditions", "correct", "accuracy"))
                    - numbers.number(P.lookup(r, "conditions", "wrong", "accuracy")) for r in rs]
            line += f" Correct − wrong: {pm(diff)}."
        line += (" Ordering " + _ordering(means, ("correct", "none", "shuffled_batch", "wrong")) + "; with "
                 "time-shuffled actions " + _ordering(means, ("correct", "none", "shuffled_time", "wrong")) + ".")
        one_class = sum(1 for r in rs for c in conds
                        if 0 in (P.lookup(r, "conditions", c, "predicted_counts") or [1, 1]))
        line += f" One-class predictions in {one_class} of {len(rs) * len(conds)} (seed, condition) pairs."
        out.append(line)
    maj = [r.get("majority_accuracy") for r in data.get("indicator", [])]
    out.append(f"Majority-class accuracy of the evaluation sets: {pm(maj)}.")
    rest = [m for m in plots.indicator_models(data) if m not in plots.main_models(data)]
    if rest:
        out.append("Protocol variants (table `table_indicator_all`): " + "; ".join(
            f"{P.label(m)} correct {pm([P.lookup(r, 'conditions', 'correct', 'accuracy') for r in groups[m]])}"
            for m in rest) + ".")
    return bullets(out)


@schemas.guarded
def action_diagnostics(data: dict) -> str:
    task = data.get("task") or {}
    out = []
    flips = task.get("oracle_flip_share") or {}
    if flips:
        out.append("With the simulator as oracle, replacing the true actions changes the label of "
                   + ", ".join(f"{100 * numbers.number(v):.1f}% ({P.cond_label(k)})" for k, v in flips.items())
                   + " of the examples: the accuracy a perfect model would lose under each perturbation.")
    cc = task.get("class_counts")
    if cc:
        out.append(f"Class balance {cc[0]}/{cc[1]} (majority {max(cc) / sum(cc):.3f}) on the {sum(cc)} labels of "
                   "one task-diagnostics set, drawn apart from every seed's evaluation set (the tables' "
                   "majority class is each seed's own); a readout of the last observed token alone "
                   f"reaches {numbers.number(task.get('last_token_accuracy')):.3f} on its held-out half.")
    groups = P.group_by(data.get("indicator", []), "model")
    conds = plots.indicator_columns(data)[1:]
    for m in plots.main_models(data):
        rs = groups[m]
        margin = [P.lookup(r, "conditions", c, "mean_abs_margin") for r in rs for c in conds]
        dist = [P.lookup(r, "conditions", c, "latent_distance_to_target") for r in rs for c in conds]
        spread = mean([r.get("target_latent_spread") for r in rs])
        rel = mean(dist) / spread if spread else math.nan
        out.append(f"{P.label(m)}: target-latent readout {pm([P.lookup(r, 'target', 'accuracy') for r in rs])} "
                   f"(|margin| {pm([P.lookup(r, 'target', 'mean_abs_margin') for r in rs], 2)}), target "
                   f"effective rank {pm([r.get('target_effective_rank') for r in rs], 2)}; after blind "
                   f"rollout |margin| {pm(margin, 2)} and predicted↔target distance {pm(dist)}, "
                   f"{rel:.1f}× the target latents' own spread.")
    return bullets(out)


@schemas.guarded
def action_binding_summary(data: dict) -> str:
    return "\n\n".join([profile_note(data), "**Action term.**", action_ratio(data),
                        "**Action-control battery.**", action_battery(data),
                        "**Indicator.**", action_indicator(data),
                        "**Diagnostics.**", action_diagnostics(data)])
