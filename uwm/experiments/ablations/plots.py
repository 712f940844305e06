"""Experiment 06 · ablations (Tables S2 and S3): its figures and tables (helpers shared by all in `uwm.plots`)."""
from __future__ import annotations

import math

from matplotlib.figure import Figure

from ... import numbers, schemas, style
from ...plots import (committed_paper, cond_label, count_cell, figure_legend, finite_values, fmt_lr, group_by,
    grouped_axis, indicator_accuracy, indicator_horizon, indicator_label, label, lookup, mean_std, model_entries,
    paper_handle, paper_point, paper_vs_all, parameter_count, pm_cell, points, preferred_order, reference_handle,
    subplots, summary_entries, symlog_axis)


# ============================================================================ 06 ablations

@schemas.unguarded("the table, the figure and the prose call it on data they have checked")
def tuning_configs(data) -> list:
    """The (hidden, lr) configurations of the LSTM-CF tuning: the configuration's order, then any other."""
    cfgs = [tuple(t) for t in (lookup(data, "config", "tuning") or [])]
    seen = list(dict.fromkeys((r.get("hidden"), r.get("lr")) for r in data["rows"]))
    return [c for c in cfgs if c in seen] + [c for c in seen if c not in cfgs]


def _tuning_conditions(data) -> list:
    return list(lookup(data, "config", "conditions") or preferred_order(
        [c for r in data["rows"] for c in (r.get("conditions") or {})], ()))


def tuning_label(h, lr) -> str:
    return f"h = {h}, lr {fmt_lr(lr)}"


@schemas.guarded
@paper_vs_all()
def table_s2_lstm_cf_tuning(data: dict):
    """LSTM-CF per (hidden, lr): target-latent accuracy and blind accuracy per condition."""
    groups = group_by(data["rows"], ("hidden", "lr"))
    conds = _tuning_conditions(data)
    header = ["configuration", "parameters", "target"] + [cond_label(c) for c in conds] + ["majority"]
    rows = []
    for h, lr in tuning_configs(data):
        rs = groups[(h, lr)]
        rows.append([tuning_label(h, lr), count_cell([parameter_count(r.get("parameters")) for r in rs]),
                     pm_cell([lookup(r, "target", "accuracy") for r in rs])]
                    + [pm_cell([lookup(r, "conditions", c, "accuracy") for r in rs]) for c in conds]
                    + [pm_cell([r.get("majority_accuracy") for r in rs])])
    return header, rows


@schemas.guarded
@paper_vs_all()
def table_s3_supervised_control(data: dict):
    """The supervised recurrent control per hidden size: accuracy with correct / wrong actions."""
    sup = data.get("supervised") or []
    groups = group_by(sup, "hidden")
    header = ["configuration", "parameters", "correct actions", "wrong actions", "correct − wrong"]
    rows = [[f"h = {h}", count_cell([parameter_count(r.get("parameters")) for r in groups[h]]),
             pm_cell([r.get("correct") for r in groups[h]]), pm_cell([r.get("wrong") for r in groups[h]]),
             pm_cell([numbers.number(r.get("correct")) - numbers.number(r.get("wrong")) for r in groups[h]])]
            for h in preferred_order(groups, tuple(lookup(data, "config", "supervised_hidden") or ()))]
    return header, rows


FULL_STATE = (("target_mean_r2",), ("blind_mean_r2",), ("per_component", "position", "target"),
              ("per_component", "position", "blind"), ("per_component", "velocity", "target"),
              ("per_component", "velocity", "blind"), ("blind_velocity_sign_accuracy",),
              ("target_velocity_sign_accuracy",))


@schemas.guarded
@paper_vs_all()
def table_full_state(data: dict):
    """Full-state probe per model: target and blind mean R², per-component R², velocity-sign
    accuracy after blind rollout (and on target latents)."""
    fs = data.get("full_state") or []
    groups = group_by(fs, "model")
    header = ["model", "target mean R²", "blind mean R²", "position R² target", "position R² blind",
              "velocity R² target", "velocity R² blind", "blind v-sign acc.", "target v-sign acc."]
    rows = [[label(m)] + [pm_cell([lookup(r, *path) for r in groups[m]]) for path in FULL_STATE]
            for m in preferred_order(groups)]
    return header, rows


SHORT_CONDITIONS = {"target": "target", "correct": "correct", "none": "none", "shuffled_batch": "shuffled",
                    "shuffled_time": "shuffled (t)", "wrong": "wrong", "reversed": "reversed", "negated": "negated"}
"""Condition names short enough to stand under each point of a group."""
PAPER_CONDITIONS = {"shuffled_batch": "shuffled"}
"""Our condition -> the paper's (lstm_cf_tuning.hH.COND): its "shuffled" is our batch shuffle."""


@schemas.guarded
def fig_s3_ablations(data: dict, paper: dict | None = None) -> Figure:
    """A, LSTM-CF tuning: target-latent and blind accuracies per (h, lr), with the majority line;
    B, supervised control, correct vs wrong actions; C, full-state probe, target vs blind R² (an
    unbounded blind R²: median, interquartile range, symlog axis, `style.UNBOUNDED_RULE`). Every
    seed, and the paper's mean ± sd where it gives one (`paper` defaults to the committed numbers)."""
    paper = committed_paper(paper)
    fig, (a, b, c) = subplots(style.TEXT_WIDTH, 2.9, 1, 3, width_ratios=[1.9, 0.85, 1.0])
    drew_paper = False
    cfgs = tuning_configs(data)
    groups = group_by(data["rows"], ("hidden", "lr"))
    cols = ["target"] + _tuning_conditions(data)
    offs = grouped_axis(a, [tuning_label(*cfg).replace(", ", "\n") for cfg in cfgs], cols, 0.85,
                        member_labels=[SHORT_CONDITIONS.get(k, cond_label(k)) for k in cols])
    accs = []
    for i, (h, lr) in enumerate(cfgs):
        for k, off in zip(cols, offs):
            v = [indicator_accuracy(r, k) for r in groups[(h, lr)]]
            accs += list(finite_values(v))
            points(a, i + off, v, "lstm_cf", width=0.12, size=3.5)
            ref = paper.get(f"lstm_cf_tuning.h{h}.{PAPER_CONDITIONS.get(k, k)}")
            drew_paper |= paper_point(a, i + off, ref, offset=0.085)
    maj = mean_std([r.get("majority_accuracy") for r in data["rows"]])[0]
    entries = []
    if not math.isnan(maj):
        a.axhline(maj, **style.REFERENCE["majority"])
        entries.append((reference_handle("majority"), "majority class"))
    a.set_ylabel(indicator_label(indicator_horizon(data, "lstm", "supervised")))
    a.set_xlim(-0.55, len(cfgs) - 0.45)
    style.panel(a, "A", "LSTM-CF tuning")

    sup = group_by(data.get("supervised") or [], "hidden")
    hs = preferred_order(sup, tuple(lookup(data, "config", "supervised_hidden") or ()))
    offs = grouped_axis(b, [f"h = {h}" for h in hs], ("correct", "wrong"), 0.6, member_labels=("correct", "wrong"))
    for i, h in enumerate(hs):
        for cond, off in zip(("correct", "wrong"), offs):
            points(b, i + off, [r.get(cond) for r in sup[h]], "supervised", width=0.2, size=3.5)
            drew_paper |= paper_point(b, i + off, paper.get(f"supervised.h{h}.{cond}"), offset=0.13)
    b.set_ylabel(indicator_label(indicator_horizon(data, "supervised", "lstm")))
    b.set_xlim(-0.55, len(hs) - 0.45)
    style.panel(b, "B", "supervised control")

    fs = group_by(data.get("full_state") or [], "model")
    models = preferred_order(fs)
    keys = ("target_mean_r2", "blind_mean_r2")
    offs = grouped_axis(c, [label(m).replace(" h", "\nh") for m in models], keys, 0.6,
                        member_labels=("target", "blind"))
    drawn = []
    for i, m in enumerate(models):
        for key, off in zip(keys, offs):
            v = [r.get(key) for r in fs[m]]
            drawn += v
            points(c, i + off, v, m, width=0.2, how="median", size=3.5)
            ref = paper.get(f"full_state.{m}.{key}")
            drew_paper |= paper_point(c, i + off, ref, offset=0.13)
            drawn += [ref[0]] if ref else []
    c.axhline(0, **style.REFERENCE["zero"])
    symlog_axis(c, drawn)
    c.set_ylabel("full-state probe mean $R^2$")
    c.set_xlim(-0.55, len(models) - 0.45)
    style.panel(c, "C", "full-state probe")
    entries = (model_entries(["lstm_cf", "supervised", *(m for m in models if style.model_base(m) != "lstm")])
               + entries
               + ([(paper_handle(), style.PAPER_LABEL)] if drew_paper else []) + summary_entries("mean", "median"))
    figure_legend(fig, entries, ncols=5)
    return fig
