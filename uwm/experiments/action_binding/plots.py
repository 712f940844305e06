"""Experiment 05 · action binding (Fig. 2, Tables 1 and 2): its figures and tables (helpers shared by all in `uwm.plots`)."""
from __future__ import annotations

import math

import numpy as np
from matplotlib.figure import Figure

from ... import numbers, schemas, style
from ...plots import paper_numbers  # noqa: F401  (the notebook's shared cells)
from ...plots import (categorical_axis, committed_paper, cond_label, condition_handle, count_cell, figure_legend,
    finite_values, group_by, in_style_order, indicator_accuracy, indicator_horizon, indicator_label, label,
    line_handle, log_axis, lookup, mean_std, MISSING, model_entries, offsets, paper_handle, paper_point,
    paper_vs_all, parameter_count, pm_cell, points, preferred_order, reference_handle, row_seeds, subplots,
    summary_entries)
from ...audit.rules import SHUFFLED


# ============================================================================ 05 action binding

def _family(p) -> str:
    """'teacher' or 'counterfactual' (cf_* variants count as counterfactual)."""
    p = str(p)
    return "teacher" if p.startswith("teacher") else "counterfactual" if p.startswith(("cf", "counterfactual")) else p


def _protocol_rank(p) -> tuple:
    fam = _family(p)
    return ({"teacher": 0, "counterfactual": 1}.get(fam, 2), p not in ("teacher", "counterfactual"))


@schemas.guarded
def protocols(data: dict) -> list:
    """Training protocols in the rows: teacher, its variants, counterfactual, its variants, the rest."""
    return _protocols(data)


def _protocols(data: dict) -> list:  # unguarded: the figures call it on data already checked
    ps = list(dict.fromkeys(r.get("protocol") for r in data["rows"]))
    return sorted(ps, key=_protocol_rank)


_OVERRIDE_NAMES = {"h1_init_scale": "H1 init", "h0_init_scale": "H0 init", "weight_decay": "wd", "lr": "lr",
                   "online_sees_future": "online sees future", "head": "head", "fed_actions": "fed actions"}


def _overrides(data, p) -> dict:
    cfg = data.get("config") or {}
    for key in ("teacher_variants", "cf_variants", "variants"):
        if isinstance(cfg.get(key), dict) and p in cfg[key]:
            flat = {}
            for k, v in (cfg[key][p] or {}).items():  # {"uwm": {"h1_init_scale": …}, "weight_decay": …}
                flat.update(v if isinstance(v, dict) else {k: v})
            return flat
    return {}


@schemas.guarded
def protocol_label(data: dict, p, sep="\n") -> str:
    """'teacher-forced' / 'counterfactual', plus what a variant changes (from the config's
    variant overrides, else H1 init and weight decay from the rows) and its seed count."""
    return _protocol_label(data, p, sep)


def _short_protocol_label(data: dict, p) -> str:
    """Fig. 2A's row label: the family for its main protocol, "+ what changes" for a variant (the
    rows of a family follow its main protocol), the seed count on a line of its own."""
    text = style.math(_protocol_label(data, p, sep="\n"))
    if "\n" not in text:
        return text
    extra = "+ " + text.split("\n", 1)[1]
    return extra.replace(" (", "\n(", 1) if " (" in extra and len(extra) > 20 else extra


def _protocol_label(data: dict, p, sep="\n") -> str:
    rs = [r for r in data["rows"] if r.get("protocol") == p]
    fam = _family(p)
    base = "teacher-forced" if fam == "teacher" else label(fam)
    if p in ("teacher", "counterfactual") or not rs:
        return base
    over = _overrides(data, p) or {k: rs[0][k] for k in ("h1_init_scale", "weight_decay") if k in rs[0]}
    parts = [_OVERRIDE_NAMES.get(k, k.replace("_", " ")) + ("" if v is True else f" {v:g}" if isinstance(v, float)
             else f" {v}") for k, v in over.items()]
    extra = ", ".join(parts) or str(p).replace("_", " ")
    n = len({r.get("seed") for r in rs})
    return f"{base}{sep}{extra}" + (f" ({n} seed{'s' if n > 1 else ''})" if n < len(row_seeds(data)) else "")


FIG2_MODELS = ("uwm_cf", "lstm_cf", "lstm_cf_matched", "uwm_teacher")
"""Fig. 2C and Table 2: the paper's comparison (UWM-CF vs LSTM-CF), the parameter-matched LSTM
and the teacher-forced UWM; every other model in the data goes to `table_indicator_all`."""


@schemas.unguarded("the figures, tables and prose call it on data they have checked")
def main_models(data) -> list:
    """The models of Fig. 2C and Table 2 (`FIG2_MODELS`) in the data; every model when it has none of them."""
    ms = indicator_models(data)
    main = [m for m in FIG2_MODELS if m in ms]
    return main or ms


@schemas.unguarded("the figures, tables and prose call it on data they have checked")
def indicator_models(data) -> list:
    """The paper's models first, then the variants alphabetically (next to their base)."""
    ms = preferred_order([r.get("model") for r in data.get("indicator", [])], FIG2_MODELS)
    return [m for m in ms if m in FIG2_MODELS] + sorted(m for m in ms if m not in FIG2_MODELS)


@schemas.unguarded("the figures, tables and prose call it on data they have checked")
def indicator_columns(data) -> list:
    """The indicator's columns: the target-latent readout, then each action condition."""
    conds = lookup(data, "config", "conditions") or preferred_order(
        [c for r in data.get("indicator", []) for c in (r.get("conditions") or {})], ())
    return ["target"] + list(conds)


@schemas.unguarded("the figures, tables and prose call it on data they have checked")
def battery_conditions(data) -> list:
    """The test-time action conditions of the action-control battery, in the configuration's order."""
    return list(lookup(data, "config", "battery") or preferred_order(
        [c for r in data.get("battery", []) for c in (r.get("hs_distance") or {})], ()))


PAPER_CONDITIONS = {SHUFFLED[0]: "shuffled"}
"""Our condition -> the paper's (hs.COND, indicator.MODEL.COND): its "shuffled" is our batch shuffle."""


def _paper_cond(k) -> str | None:
    return None if k == "target" or (k.startswith("shuffled") and k not in PAPER_CONDITIONS) else PAPER_CONDITIONS.get(k, k)


def protocol_model(p) -> str:
    """The model key a protocol trains: UWM-JEPA, teacher-forced (open) or counterfactual (filled)."""
    return "uwm_teacher" if _family(p) == "teacher" else "uwm_cf"


def _action_term_panel(a, data: dict, paper: dict) -> tuple[list, bool]:
    """Fig. 2A on `a`: ‖H1‖/‖H0‖ at the end of training per protocol, one row each, on a log
    axis, the paper's value of the protocol beside ours. Returns the models drawn and whether a
    value of the paper was."""
    drew_paper, models = False, []
    ps = _protocols(data)
    groups = group_by(data["rows"], "protocol")
    along = []
    for i, p in enumerate(ps):  # horizontal: the protocol labels are long
        v = finite_values([r.get("h1_h0_ratio") for r in groups[p]])
        if not v.size:
            continue
        m = protocol_model(p)
        models.append(m)
        points(a, i - 0.1, v, m, width=0.35, horizontal=True)
        ref = paper.get(f"h1h0.{p}")
        drew_paper |= paper_point(a, i, ref, horizontal=True, offset=0.28)
        along += list(v) + ([ref[0] - (ref[1] or 0), ref[0] + (ref[1] or 0)] if ref else [])
    a.set_yticks(range(len(ps)))
    a.set_yticklabels([_short_protocol_label(data, p) for p in ps], fontsize=style.FONT["note"],
                      linespacing=1.0)
    a.set_ylim(len(ps) - 0.5, -0.6)
    log_axis(a, along, "x", marks=(1,))
    a.set_xlabel(r"$\|H_1\| / \|H_0\|$ at the end of training")
    style.panel(a, "A", "action term")
    return models, drew_paper


def _battery_panel(b, data: dict, paper: dict) -> tuple[list, bool]:
    """Fig. 2B on `b`: the HS distance of the final predicted state to the CF target per
    test-time condition and model, each seed's conditions joined by a thin line, on a log axis;
    the paper's distances beside UWM-JEPA-CF's. Returns the models drawn and whether a value of
    the paper was."""
    drew_paper, models = False, []
    conds = battery_conditions(data)
    bgroups = group_by(data.get("battery", []), "model")
    bmodels = in_style_order(bgroups)
    offs = offsets(len(bmodels), 0.45)
    spread = []
    for m, off in zip(bmodels, offs):
        st = style.model_style(m)
        models.append(m)
        for r in bgroups[m]:
            y = [numbers.number(lookup(r, "hs_distance", k)) for k in conds]
            spread += y
            style.tag(b.plot(np.arange(len(conds)) + off, y, color=st["color"], lw=0.5, alpha=0.35,
                             ls="-" if st["filled"] else "--", zorder=1), m)
        for j, k in enumerate(conds):
            points(b, j + off, [lookup(r, "hs_distance", k) for r in bgroups[m]], m, width=0.2)
            if m == "uwm_cf" and _paper_cond(k):
                ref = paper.get(f"hs.{_paper_cond(k)}")
                drew_paper |= paper_point(b, j, ref, offset=off + 0.2)
                spread += [ref[0] - (ref[1] or 0)] if ref else []
    categorical_axis(b, [style.math(cond_label(k)) for k in conds], rotation=40)
    log_axis(b, spread, "y", marks=(1, 3))
    b.set_ylabel("HS distance to the CF target")
    style.panel(b, "B", "action-control battery")
    return models, drew_paper


def _indicator_panel(c, data: dict, paper: dict) -> tuple[list, bool, list]:
    """Fig. 2C on `c`: the indicator accuracy per column (the target-latent readout, then each
    condition) and model of Fig. 2C, the paper's values beside ours, and the majority class.
    Returns the models drawn, whether a value of the paper was, and the legend entry of the
    majority line (none without one)."""
    drew_paper, models = False, []
    columns = indicator_columns(data)
    igroups = group_by(data.get("indicator", []), "model")
    imodels = in_style_order(main_models(data))
    offs = offsets(len(imodels), 0.8)
    accs = []
    for m, off in zip(imodels, offs):
        models.append(m)
        for j, k in enumerate(columns):
            v = [indicator_accuracy(r, k) for r in igroups[m]]
            accs += list(finite_values(v))
            points(c, j + off, v, m, width=0.16, size=3.5)
            pk = _paper_cond(k)
            ref = paper.get(f"indicator.{m}.{pk}") if pk else None
            drew_paper |= paper_point(c, j, ref, offset=off + 0.09)
            accs += [ref[0]] if ref else []
    maj = mean_std([r.get("majority_accuracy") for r in data.get("indicator", [])])[0]
    entries = []
    if not math.isnan(maj):
        c.axhline(maj, **style.REFERENCE["majority"])
        entries.append((reference_handle("majority"), "majority class"))
        accs.append(maj)
    c.axvline(0.5, **style.REFERENCE["level"])
    categorical_axis(c, [cond_label(k) for k in columns], rotation=40)
    c.set_ylim(max(0.0, min(accs) - 0.04), min(1.0, max(accs) + 0.04) + 0.01)
    c.set_ylabel(indicator_label(indicator_horizon(data, "counterfactual", "lstm")))
    style.panel(c, "C", "hidden-velocity indicator")
    return models, drew_paper, entries


@schemas.guarded
def fig2_action_binding(data: dict, paper: dict | None = None) -> Figure:
    """Fig. 2: A, ‖H1‖/‖H0‖ at the end of training per protocol on a log axis (every seed, the
    mean with its 95 % bootstrap interval, the paper's value of the protocol, id h1h0.PROTOCOL);
    B, HS distance of the final predicted state to the CF target per test-time condition (seeds
    joined by thin lines; log axis: the paper's distances are some thirty times smaller); C,
    indicator accuracy per condition and model with the majority-class line (the target-latent
    readout first, for reference). `paper` defaults to the committed `paper_numbers()`."""
    paper = committed_paper(paper)
    fig, (a, b, c) = subplots(style.TEXT_WIDTH, 3.2, 1, 3, width_ratios=[1.05, 1.1, 1.45])
    models_a, paper_a = _action_term_panel(a, data, paper)
    models_b, paper_b = _battery_panel(b, data, paper)
    models_c, paper_c, references = _indicator_panel(c, data, paper)
    entries = (model_entries(models_a + models_b + models_c) + references
               + ([(paper_handle(), style.PAPER_LABEL)] if paper_a or paper_b or paper_c else []))
    figure_legend(fig, entries + summary_entries("mean"), ncols=4)
    return fig


@schemas.guarded
def fig_ratio_curves(data: dict, paper: dict | None = None) -> Figure:
    """‖H1‖/‖H0‖ over training on a log axis (as in Fig. 2A), one panel per target family
    (teacher-forced | counterfactual): the family's main protocol in UWM-JEPA's colour, its
    variants grey, one thin line per seed, and the paper's value at the end of training."""
    paper = committed_paper(paper)
    ps = _protocols(data)
    fams = preferred_order([_family(p) for p in ps], ("teacher", "counterfactual"))
    fig, axes = subplots(style.TEXT_WIDTH, 3.3, 1, len(fams), sharey=True)
    entries, drew_paper, along, last = [], False, [], 0.0
    for j, (ax, fam) in enumerate(zip(axes, fams)):
        mine = [p for p in ps if _family(p) == fam]
        variants = iter(zip(style.CONDITION_LINES[1:], (style.GREYS["dark"], style.GREYS["mid"])
                            * len(style.CONDITION_LINES)))
        for p in mine:
            main = p in ("teacher", "counterfactual")
            m = protocol_model(p)
            ls, col = ("-", style.model_style(m)["color"]) if main else next(variants)
            for r in (r for r in data["rows"] if r.get("protocol") == p):
                curve = np.asarray(r.get("ratio_curve") or [], float).reshape(-1, 2)
                if len(curve):
                    line = ax.plot(curve[:, 0], curve[:, 1], color=col, ls=ls, lw=0.7, alpha=0.8,
                                   zorder=3 if main else 2)
                    if main:
                        style.tag(line, m)
                    along += list(curve[:, 1])
                    last = max(last, float(curve[-1, 0]))
            name = style.math(_protocol_label(data, p, sep=", "))
            entries.append((line_handle(m), f"{label(m)} ({name})") if main else (condition_handle(ls, col), name))
        ax.set_xlabel("training step")
        if j == 0:
            ax.set_ylabel(r"$\|H_1\| / \|H_0\|$")
        style.panel(ax, "ABCDEFGH"[j % 8] if len(fams) > 1 else "",
                    "teacher-forced" if fam == "teacher" else label(fam))
    for ax, fam in zip(axes, fams):
        ref = paper.get(f"h1h0.{fam}")
        if paper_point(ax, last * 1.04, ref):
            drew_paper = True
            along += [ref[0] - (ref[1] or 0), ref[0] + (ref[1] or 0)]
        ax.set_xlim(-0.02 * last, last * 1.08)
    log_axis(axes[0], along, "y", marks=(1,))
    entries += [(paper_handle(), style.PAPER_LABEL + ", end of training")] if drew_paper else []
    figure_legend(fig, entries, ncols=2)
    return fig


@schemas.guarded
@paper_vs_all()
def table1_action_controls(data: dict):
    """HS distance to the CF target per test-time condition (mean ± std over seeds), one column
    per model in the battery, and the commutator ratio in the last row."""
    groups = group_by(data.get("battery", []), "model")
    models = preferred_order(groups)
    header = ["test-time action condition"] + [f"{label(m)}: HS distance" for m in models]
    rows = [[cond_label(k)] + [pm_cell([lookup(r, "hs_distance", k) for r in groups[m]], 4) for m in models]
            for k in battery_conditions(data)]
    rows.append(["commutator ‖[H0,H1]‖/(‖H0‖‖H1‖)"]
                + [pm_cell([r.get("commutator_ratio") for r in groups[m]], 2) for m in models])
    return header, rows


@schemas.guarded
@paper_vs_all()
def table2_indicator(data: dict):
    """Indicator accuracy per condition (rows) and model (columns): the readout on target
    latents first, then blind rollouts per action condition, then the majority class."""
    groups = group_by(data.get("indicator", []), "model")
    models = main_models(data)
    header = ["condition"] + [label(m) for m in models]
    rows = [[cond_label(k) if k != "target" else "target latent (no rollout)"]
            + [pm_cell([indicator_accuracy(r, k) for r in groups[m]]) for m in models]
            for k in indicator_columns(data)]
    rows.append(["majority class"] + [pm_cell([r.get("majority_accuracy") for r in groups[m]]) for m in models])
    return header, rows


@schemas.guarded
def table_indicator_all(data: dict):
    """Every model (protocol variant) in the indicator rows: seeds, target-latent and blind
    accuracy per condition, and the majority class."""
    groups = group_by(data.get("indicator", []), "model")
    cols = indicator_columns(data)
    header = ["model", "seeds"] + [cond_label(k) for k in cols] + ["majority class", "parameters"]
    rows = [[label(m), str(len(groups[m]))] + [pm_cell([indicator_accuracy(r, k) for r in groups[m]]) for k in cols]
            + [pm_cell([r.get("majority_accuracy") for r in groups[m]]),
               count_cell([parameter_count(r.get("parameters")) for r in groups[m]])]
            for m in indicator_models(data)]
    return header, rows


def _counts(rs, path) -> str:
    cs = [lookup(r, *path) for r in rs]
    return ", ".join("/".join(str(int(x)) for x in c) if c else MISSING for c in cs)


@schemas.guarded
def table_indicator_diagnostics(data: dict):
    """Per model and condition: accuracy, predicted-class counts per seed, mean |logit margin|,
    mean latent distance predicted ↔ target, true class counts and majority accuracy."""
    groups = group_by(data.get("indicator", []), "model")
    seeds = "/".join(str(s) for s in row_seeds(data))
    header = ["model", "condition", "accuracy", f"predicted 0/1 (seeds {seeds})", "mean |margin|",
              "latent distance pred↔target", "target-latent spread", f"true 0/1 (seeds {seeds})",
              "majority accuracy"]
    rows = []
    for m in indicator_models(data):
        rs = groups[m]
        for k in indicator_columns(data):
            path = ("target",) if k == "target" else ("conditions", k)
            rows.append([label(m), cond_label(k), pm_cell([lookup(r, *path, "accuracy") for r in rs]),
                         _counts(rs, (*path, "predicted_counts")),
                         pm_cell([lookup(r, *path, "mean_abs_margin") for r in rs], 2),
                         MISSING if k == "target" else
                         pm_cell([lookup(r, *path, "latent_distance_to_target") for r in rs], 3),
                         pm_cell([r.get("target_latent_spread") for r in rs], 3),
                         _counts(rs, ("class_counts",)), pm_cell([r.get("majority_accuracy") for r in rs])])
    return header, rows


@schemas.guarded
def table_target_latents(data: dict):
    """Is the encoder alive? Per model: readout accuracy on its own target latents, their
    covariance effective rank and spread, parameters."""
    groups = group_by(data.get("indicator", []), "model")
    header = ["model", "target-latent accuracy", "target effective rank", "target-latent spread",
              "majority accuracy", "parameters"]
    rows = [[label(m), pm_cell([lookup(r, "target", "accuracy") for r in groups[m]]),
             pm_cell([r.get("target_effective_rank") for r in groups[m]], 2),
             pm_cell([r.get("target_latent_spread") for r in groups[m]], 3),
             pm_cell([r.get("majority_accuracy") for r in groups[m]]),
             count_cell([parameter_count(r.get("parameters")) for r in groups[m]])]
            for m in indicator_models(data)]
    return header, rows


@schemas.guarded
def table_task_diagnostics(data: dict):
    """The task itself (simulator oracle): label flip share per action perturbation, class
    balance, majority accuracy, and the accuracy of a readout of the last observed token."""
    task = data.get("task") or {}
    header = ["quantity", "value"]
    rows = [[f"oracle label flips: {cond_label(k)}", f"{numbers.number(v):.3f}"]
            for k, v in (task.get("oracle_flip_share") or {}).items()]
    cc = task.get("class_counts")
    if cc:
        rows.append(["class counts 0/1", "/".join(str(int(x)) for x in cc)])
        rows.append(["majority accuracy", f"{max(cc) / sum(cc):.3f}"])
    if "last_token_accuracy" in task:
        rows.append(["last-token-only accuracy", f"{numbers.number(task['last_token_accuracy']):.3f}"])
    if "n" in task:
        rows.append(["examples", str(task["n"])])
    return header, rows
