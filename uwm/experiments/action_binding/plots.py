"""Experiment 05 · action binding (Fig. 2, Tables 1 and 2): its figures and tables (helpers shared by all in `uwm.plots`)."""
from __future__ import annotations

import math

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from ... import schemas, style
from ...plots import best_cells, paper_numbers  # noqa: F401  (the notebook's shared cells)
from ...plots import (_categorical, _ci_err, _count_cell, _errorbar_points, _figure, _finite,
    _get, _groups, _indicator_acc, _is_teacher, _num, _offsets, _order, _panel, _params,
    _plain_log_labels, _pm, _seeds, color, cond_label, label, mean_std, MISSING, PAPER_STYLE,
    paper_vs_all)


# ============================================================================ 05 action binding

def _family(p) -> str:
    """'teacher' or 'counterfactual' (cf_* variants count as counterfactual)."""
    p = str(p)
    return "teacher" if p.startswith("teacher") else "counterfactual" if p.startswith(("cf", "counterfactual")) else p


def _protocol_rank(p) -> tuple:
    fam = _family(p)
    return ({"teacher": 0, "counterfactual": 1}.get(fam, 2), p not in ("teacher", "counterfactual"))


def protocols(data: dict) -> list:
    """Training protocols in the rows: teacher, its variants, counterfactual, its variants, the rest."""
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


def protocol_label(data: dict, p, sep="\n") -> str:
    """'teacher-forced' / 'counterfactual', plus what a variant changes (from the config's
    variant overrides, else H1 init and weight decay from the rows) and its seed count."""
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
    return f"{base}{sep}{extra}" + (f" ({n} seed{'s' if n > 1 else ''})" if n < len(_seeds(data)) else "")


_CYCLE = ("#000000", "#E69F00", "#009E73", "#CC79A7", "#56B4E9", "#D55E00", "#0072B2", "#999999")


def _protocol_colors(ps) -> dict:
    """Family colours for bar charts: teacher grey, counterfactual UWM blue."""
    return {p: style.COLORS["uwm"] if _family(p) == "counterfactual" else style.COLORS["baseline"] for p in ps}


FIG2_MODELS = ("uwm_cf", "lstm_cf", "lstm_cf_matched", "uwm_teacher")
"""Fig. 2C and Table 2: the paper's comparison (UWM-CF vs LSTM-CF), the parameter-matched LSTM
and the teacher-forced UWM; every other model in the data goes to `table_indicator_all`."""


def _main_models(data) -> list:
    ms = _indicator_models(data)
    main = [m for m in FIG2_MODELS if m in ms]
    return main or ms


def _indicator_models(data) -> list:
    """The paper's models first, then the variants alphabetically (next to their base)."""
    ms = _order([r.get("model") for r in data.get("indicator", [])], FIG2_MODELS)
    return [m for m in ms if m in FIG2_MODELS] + sorted(m for m in ms if m not in FIG2_MODELS)


def _indicator_columns(data) -> list:
    conds = _get(data, "config", "conditions") or _order(
        [c for r in data.get("indicator", []) for c in (r.get("conditions") or {})], ())
    return ["target"] + list(conds)


def _battery_conditions(data) -> list:
    return list(_get(data, "config", "battery") or _order(
        [c for r in data.get("battery", []) for c in (r.get("hs_distance") or {})], ()))


def fig2_action_binding(data: dict, paper: dict | None = None) -> Figure:
    """Fig. 2: A, ‖H1‖/‖H0‖ at the end of training per protocol (bars = mean, points = seeds);
    B, HS distance of the final predicted state to the CF target per test-time condition
    (seeds joined by thin lines); C, indicator accuracy per condition and model with the
    majority-class line (the target-latent readout first, for reference).
    paper: `paper_numbers()`; the paper's ‖H1‖/‖H0‖ of a protocol (id h1h0.PROTOCOL) is drawn
    in A as a faint diamond."""
    fig, (a, b, c) = _figure(style.TEXT_WIDTH, 3.0, 1, 3, width_ratios=[1.05, 1.2, 1.55])
    paper = paper or {}
    drew_paper = False
    ps = protocols(data)
    cols = _protocol_colors(ps)
    groups = _groups(data["rows"], "protocol")
    for i, p in enumerate(ps):  # horizontal: the protocol labels are long
        v = _finite([r.get("h1_h0_ratio") for r in groups[p]])
        if not v.size:
            continue
        mu = mean_std(v)[0]
        variant = p not in ("teacher", "counterfactual")
        a.barh(i, mu, height=0.6, color=cols[p], alpha=0.15 if variant else 0.3, edgecolor=cols[p], lw=0.6,
               hatch="///" if variant else None)
        a.scatter(v, i + _offsets(v.size, 0.35), s=6, color=cols[p], linewidths=0, zorder=3)
        lo, hi = _ci_err(v, mu)
        a.errorbar([mu], [i], xerr=[[lo], [hi]], fmt="o", ms=4, color=cols[p],
                   capsize=2, elinewidth=0.8, zorder=4)
        ref = paper.get(f"h1h0.{p}")
        if ref:
            a.scatter([ref[0]], [i], **PAPER_STYLE)
            drew_paper = True
        a.annotate(f"{mu:.2f}", (max(mu + hi, v.max(), ref[0] if ref else 0.0), i), xytext=(3, 0),
                   textcoords="offset points", va="center", fontsize=6)
    a.set_yticks(range(len(ps)))
    a.set_yticklabels([protocol_label(data, p) for p in ps], fontsize=5.5)
    a.invert_yaxis()
    a.set_xlabel("‖H₁‖ / ‖H₀‖ (end of training)")
    a.set_xlim(0, a.get_xlim()[1] * 1.2)
    if drew_paper:
        a.legend([Line2D([], [], ls="", marker="D", mfc="none", mec="#555555", alpha=0.6, ms=3.5)], ["paper"],
                 loc="lower right", fontsize=5.5)
    _panel(a, "A", "action term")

    conds = _battery_conditions(data)
    bgroups = _groups(data.get("battery", []), "model")
    bmodels = _order(bgroups)
    offs = _offsets(len(bmodels), 0.45)
    for m, off in zip(bmodels, offs):
        col, open_ = color(m), _is_teacher(m)
        for r in bgroups[m]:
            y = [_num(_get(r, "hs_distance", k)) for k in conds]
            b.plot(np.arange(len(conds)) + off, y, color=col, lw=0.5, alpha=0.3 if open_ else 0.45,
                   ls="--" if open_ else "-", zorder=1)
        for j, k in enumerate(conds):
            _errorbar_points(b, j + off, [_get(r, "hs_distance", k) for r in bgroups[m]], col,
                             width=0.2, hatch="x" if open_ else None,
                             label=label(m) if j == 0 else None)
    _categorical(b, [cond_label(k) for k in conds], rotation=35)
    b.set_ylabel("HS distance to CF target")
    _panel(b, "B", "action-control battery")

    columns = _indicator_columns(data)
    igroups = _groups(data.get("indicator", []), "model")
    imodels = _main_models(data)
    offs = _offsets(len(imodels), 0.8)
    w = 0.8 / max(len(imodels), 1)
    for m, off in zip(imodels, offs):
        for j, k in enumerate(columns):
            _errorbar_points(c, j + off, [_indicator_acc(r, k) for r in igroups[m]], color(m), width=w,
                             bar=True, hatch="///" if _is_teacher(m) else "..." if m.endswith("matched") else None,
                             label=label(m) if j == 0 else None, mean_size=3)
    maj = mean_std([r.get("majority_accuracy") for r in data.get("indicator", [])])[0]
    if not math.isnan(maj):
        c.axhline(maj, color="black", ls="--", lw=0.8, label="majority class")
    c.axvline(0.5, color=style.COLORS["baseline"], ls=":", lw=0.6)
    _categorical(c, [cond_label(k) for k in columns], rotation=35)
    c.set_ylim(0, 1.02)
    c.set_yticks(np.linspace(0, 1, 6))
    K = _get(data, "config", "counterfactual", "env", "horizon", default="K")
    c.set_ylabel(f"accuracy on 1[v(t+{K}) > 0]")
    _panel(c, "C", "hidden-velocity indicator")
    # One legend for B and C, below the axes: inside, it covered data.
    handles, labels = {}, []
    for ax in (b, c):
        for h, l in zip(*ax.get_legend_handles_labels()):
            if l not in handles:
                handles[l] = h
                labels.append(l)
    if labels:
        fig.legend([handles[l] for l in labels], labels, loc="outside lower right", ncols=min(len(labels), 6),
                   fontsize=5.5, handlelength=1.5, columnspacing=1.0)
    return fig


def fig_ratio_curves(data: dict) -> Figure:
    """‖H1‖/‖H0‖ over training, one panel per target family (teacher-forced | counterfactual),
    one colour per protocol, one line style per seed (log axis)."""
    ps = protocols(data)
    fams = _order([_family(p) for p in ps], ("teacher", "counterfactual"))
    fig, axes = _figure(style.TEXT_WIDTH * 0.75, 2.6, 1, len(fams), sharey=True)
    styles = ("-", "--", ":", "-.")
    seeds = _order([r.get("seed") for r in data["rows"]], ())
    for j, (ax, fam) in enumerate(zip(axes, fams)):
        mine = [p for p in ps if _family(p) == fam]
        handles = []
        for p, col in zip(mine, _CYCLE):
            for r in (r for r in data["rows"] if r.get("protocol") == p):
                curve = np.asarray(r.get("ratio_curve") or [], float).reshape(-1, 2)
                if len(curve):
                    ls = styles[seeds.index(r.get("seed")) % len(styles)]
                    ax.plot(curve[:, 0], curve[:, 1], color=col, ls=ls, marker="o", ms=2, lw=0.9, alpha=0.85)
            handles.append(Line2D([], [], color=col, lw=1.2, marker="o", ms=2))
        ax.set_yscale("log")
        _plain_log_labels(ax.yaxis)
        ax.set_xlabel("training step")
        if j == 0:
            ax.set_ylabel("‖H₁‖ / ‖H₀‖")
        _panel(ax, "ABCDEFGH"[j % 8] if len(fams) > 1 else "", "teacher-forced" if fam == "teacher" else label(fam))
        # below the panel, not over the curves
        ax.legend(handles, [protocol_label(data, p, sep=", ") for p in mine], loc="upper center",
                  bbox_to_anchor=(0.5, -0.3), fontsize=5)
    fig.legend([Line2D([], [], color="black", ls=styles[i % len(styles)], lw=0.9) for i in range(len(seeds))],
               [f"seed {s}" for s in seeds], loc="outside lower center", ncols=len(seeds), fontsize=5.5)
    return fig


@paper_vs_all()
def table1_action_controls(data: dict):
    """HS distance to the CF target per test-time condition (mean ± std over seeds), one column
    per model in the battery, and the commutator ratio in the last row."""
    groups = _groups(data.get("battery", []), "model")
    models = _order(groups)
    header = ["test-time action condition"] + [f"{label(m)}: HS distance" for m in models]
    rows = [[cond_label(k)] + [_pm([_get(r, "hs_distance", k) for r in groups[m]], 4) for m in models]
            for k in _battery_conditions(data)]
    rows.append(["commutator ‖[H0,H1]‖/(‖H0‖‖H1‖)"]
                + [_pm([r.get("commutator_ratio") for r in groups[m]], 2) for m in models])
    return header, rows


@paper_vs_all()
def table2_indicator(data: dict):
    """Indicator accuracy per condition (rows) and model (columns): the readout on target
    latents first, then blind rollouts per action condition, then the majority class."""
    groups = _groups(data.get("indicator", []), "model")
    models = _main_models(data)
    header = ["condition"] + [label(m) for m in models]
    rows = [[cond_label(k) if k != "target" else "target latent (no rollout)"]
            + [_pm([_indicator_acc(r, k) for r in groups[m]]) for m in models]
            for k in _indicator_columns(data)]
    rows.append(["majority class"] + [_pm([r.get("majority_accuracy") for r in groups[m]]) for m in models])
    return header, rows


def table_indicator_all(data: dict):
    """Every model (protocol variant) in the indicator rows: seeds, target-latent and blind
    accuracy per condition, and the majority class."""
    groups = _groups(data.get("indicator", []), "model")
    cols = _indicator_columns(data)
    header = ["model", "seeds"] + [cond_label(k) for k in cols] + ["majority class", "parameters"]
    rows = [[label(m), str(len(groups[m]))] + [_pm([_indicator_acc(r, k) for r in groups[m]]) for k in cols]
            + [_pm([r.get("majority_accuracy") for r in groups[m]]),
               _count_cell([_params(r.get("parameters")) for r in groups[m]])]
            for m in _indicator_models(data)]
    return header, rows


def _counts(rs, path) -> str:
    cs = [_get(r, *path) for r in rs]
    return ", ".join("/".join(str(int(x)) for x in c) if c else MISSING for c in cs)


def table_indicator_diagnostics(data: dict):
    """Per model and condition: accuracy, predicted-class counts per seed, mean |logit margin|,
    mean latent distance predicted ↔ target, true class counts and majority accuracy."""
    groups = _groups(data.get("indicator", []), "model")
    seeds = "/".join(str(s) for s in _seeds(data))
    header = ["model", "condition", "accuracy", f"predicted 0/1 (seeds {seeds})", "mean |margin|",
              "latent distance pred↔target", "target-latent spread", f"true 0/1 (seeds {seeds})",
              "majority accuracy"]
    rows = []
    for m in _indicator_models(data):
        rs = groups[m]
        for k in _indicator_columns(data):
            path = ("target",) if k == "target" else ("conditions", k)
            rows.append([label(m), cond_label(k), _pm([_get(r, *path, "accuracy") for r in rs]),
                         _counts(rs, (*path, "predicted_counts")),
                         _pm([_get(r, *path, "mean_abs_margin") for r in rs], 2),
                         MISSING if k == "target" else
                         _pm([_get(r, *path, "latent_distance_to_target") for r in rs], 3),
                         _pm([r.get("target_latent_spread") for r in rs], 3),
                         _counts(rs, ("class_counts",)), _pm([r.get("majority_accuracy") for r in rs])])
    return header, rows


def table_target_latents(data: dict):
    """Is the encoder alive? Per model: readout accuracy on its own target latents, their
    covariance effective rank and spread, parameters."""
    groups = _groups(data.get("indicator", []), "model")
    header = ["model", "target-latent accuracy", "target effective rank", "target-latent spread",
              "majority accuracy", "parameters"]
    rows = [[label(m), _pm([_get(r, "target", "accuracy") for r in groups[m]]),
             _pm([r.get("target_effective_rank") for r in groups[m]], 2),
             _pm([r.get("target_latent_spread") for r in groups[m]], 3),
             _pm([r.get("majority_accuracy") for r in groups[m]]),
             _count_cell([_params(r.get("parameters")) for r in groups[m]])]
            for m in _indicator_models(data)]
    return header, rows


def table_task_diagnostics(data: dict):
    """The task itself (simulator oracle): label flip share per action perturbation, class
    balance, majority accuracy, and the accuracy of a readout of the last observed token."""
    task = data.get("task") or {}
    header = ["quantity", "value"]
    rows = [[f"oracle label flips: {cond_label(k)}", f"{_num(v):.3f}"]
            for k, v in (task.get("oracle_flip_share") or {}).items()]
    cc = task.get("class_counts")
    if cc:
        rows.append(["class counts 0/1", "/".join(str(int(x)) for x in cc)])
        rows.append(["majority accuracy", f"{max(cc) / sum(cc):.3f}"])
    if "last_token_accuracy" in task:
        rows.append(["last-token-only accuracy", f"{_num(task['last_token_accuracy']):.3f}"])
    if "n" in task:
        rows.append(["examples", str(task["n"])])
    return header, rows


# Every public fig_*/table_* builder refuses NaN, infinities, wrong-typed values and keys missing on
# one seed (uwm.schemas.value_problem) instead of drawing or averaging around them.
schemas.guard_module(globals())
