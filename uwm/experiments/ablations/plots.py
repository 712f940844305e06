"""Experiment 06 · ablations (Tables S2 and S3): its figures and tables (helpers shared by all in `uwm.plots`)."""
from __future__ import annotations

import math

from matplotlib.figure import Figure

from ... import schemas, style
from ...plots import (_count_cell, _figure, _finite, _fmt_lr, _get, _groups, _indicator_acc, _num, _order,
    _indicator_horizon, _panel, _params, _pm, committed_paper, cond_label, figure_legend, grouped_axis,
    indicator_label, label, mean_std, model_entries,
    paper_handle, paper_point, paper_vs_all, points, reference_handle, summary_entries, symlog_axis)


# ============================================================================ 06 ablations

def _tuning_configs(data) -> list:
    cfgs = [tuple(t) for t in (_get(data, "config", "tuning") or [])]
    seen = list(dict.fromkeys((r.get("hidden"), r.get("lr")) for r in data["rows"]))
    return [c for c in cfgs if c in seen] + [c for c in seen if c not in cfgs]


def _tuning_conditions(data) -> list:
    return list(_get(data, "config", "conditions") or _order(
        [c for r in data["rows"] for c in (r.get("conditions") or {})], ()))


def tuning_label(h, lr) -> str:
    return f"h = {h}, lr {_fmt_lr(lr)}"


@paper_vs_all()
def table_s2_lstm_cf_tuning(data: dict):
    """LSTM-CF per (hidden, lr): target-latent accuracy and blind accuracy per condition."""
    groups = _groups(data["rows"], ("hidden", "lr"))
    conds = _tuning_conditions(data)
    header = ["configuration", "parameters", "target"] + [cond_label(c) for c in conds] + ["majority"]
    rows = []
    for h, lr in _tuning_configs(data):
        rs = groups[(h, lr)]
        rows.append([tuning_label(h, lr), _count_cell([_params(r.get("parameters")) for r in rs]),
                     _pm([_get(r, "target", "accuracy") for r in rs])]
                    + [_pm([_get(r, "conditions", c, "accuracy") for r in rs]) for c in conds]
                    + [_pm([r.get("majority_accuracy") for r in rs])])
    return header, rows


@paper_vs_all()
def table_s3_supervised_control(data: dict):
    """The supervised recurrent control per hidden size: accuracy with correct / wrong actions."""
    sup = data.get("supervised") or []
    groups = _groups(sup, "hidden")
    header = ["configuration", "parameters", "correct actions", "wrong actions", "correct − wrong"]
    rows = [[f"h = {h}", _count_cell([_params(r.get("parameters")) for r in groups[h]]),
             _pm([r.get("correct") for r in groups[h]]), _pm([r.get("wrong") for r in groups[h]]),
             _pm([_num(r.get("correct")) - _num(r.get("wrong")) for r in groups[h]])]
            for h in _order(groups, tuple(_get(data, "config", "supervised_hidden") or ()))]
    return header, rows


FULL_STATE = (("target_mean_r2",), ("blind_mean_r2",), ("per_component", "position", "target"),
              ("per_component", "position", "blind"), ("per_component", "velocity", "target"),
              ("per_component", "velocity", "blind"), ("blind_velocity_sign_accuracy",),
              ("target_velocity_sign_accuracy",))


@paper_vs_all()
def table_full_state(data: dict):
    """Full-state probe per model: target and blind mean R², per-component R², velocity-sign
    accuracy after blind rollout (and on target latents)."""
    fs = data.get("full_state") or []
    groups = _groups(fs, "model")
    header = ["model", "target mean R²", "blind mean R²", "position R² target", "position R² blind",
              "velocity R² target", "velocity R² blind", "blind v-sign acc.", "target v-sign acc."]
    rows = [[label(m)] + [_pm([_get(r, *path) for r in groups[m]]) for path in FULL_STATE]
            for m in _order(groups)]
    return header, rows


SHORT_CONDITIONS = {"target": "target", "correct": "correct", "none": "none", "shuffled_batch": "shuffled",
                    "shuffled_time": "shuffled (t)", "wrong": "wrong", "reversed": "reversed", "negated": "negated"}
"""Condition names short enough to stand under each point of a group."""
PAPER_CONDITIONS = {"shuffled_batch": "shuffled"}
"""Our condition -> the paper's (lstm_cf_tuning.hH.COND): its "shuffled" is our batch shuffle."""


def fig_s3_ablations(data: dict, paper: dict | None = None) -> Figure:
    """A, LSTM-CF tuning: target-latent and blind accuracies per (h, lr), with the majority line;
    B, supervised control, correct vs wrong actions; C, full-state probe, target vs blind R² (an
    unbounded blind R²: median, interquartile range, symlog axis, `style.UNBOUNDED_RULE`). Every
    seed, and the paper's mean ± sd where it gives one (`paper` defaults to the committed numbers)."""
    paper = committed_paper(paper)
    fig, (a, b, c) = _figure(style.TEXT_WIDTH, 2.9, 1, 3, width_ratios=[1.9, 0.85, 1.0])
    drew_paper = False
    cfgs = _tuning_configs(data)
    groups = _groups(data["rows"], ("hidden", "lr"))
    cols = ["target"] + _tuning_conditions(data)
    offs = grouped_axis(a, [tuning_label(*cfg).replace(", ", "\n") for cfg in cfgs], cols, 0.85,
                        member_labels=[SHORT_CONDITIONS.get(k, cond_label(k)) for k in cols])
    accs = []
    for i, (h, lr) in enumerate(cfgs):
        for k, off in zip(cols, offs):
            v = [_indicator_acc(r, k) for r in groups[(h, lr)]]
            accs += list(_finite(v))
            points(a, i + off, v, "lstm_cf", width=0.12, size=3.5)
            ref = paper.get(f"lstm_cf_tuning.h{h}.{PAPER_CONDITIONS.get(k, k)}")
            drew_paper |= paper_point(a, i + off, ref, offset=0.085)
    maj = mean_std([r.get("majority_accuracy") for r in data["rows"]])[0]
    entries = []
    if not math.isnan(maj):
        a.axhline(maj, **style.REFERENCE["majority"])
        entries.append((reference_handle("majority"), "majority class"))
    a.set_ylabel(indicator_label(_indicator_horizon(data, "lstm", "supervised")))
    a.set_xlim(-0.55, len(cfgs) - 0.45)
    _panel(a, "A", "LSTM-CF tuning")

    sup = _groups(data.get("supervised") or [], "hidden")
    hs = _order(sup, tuple(_get(data, "config", "supervised_hidden") or ()))
    offs = grouped_axis(b, [f"h = {h}" for h in hs], ("correct", "wrong"), 0.6, member_labels=("correct", "wrong"))
    for i, h in enumerate(hs):
        for cond, off in zip(("correct", "wrong"), offs):
            points(b, i + off, [r.get(cond) for r in sup[h]], "supervised", width=0.2, size=3.5)
            drew_paper |= paper_point(b, i + off, paper.get(f"supervised.h{h}.{cond}"), offset=0.13)
    b.set_ylabel(indicator_label(_indicator_horizon(data, "supervised", "lstm")))
    b.set_xlim(-0.55, len(hs) - 0.45)
    _panel(b, "B", "supervised control")

    fs = _groups(data.get("full_state") or [], "model")
    models = _order(fs)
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
    _panel(c, "C", "full-state probe")
    entries = (model_entries(["lstm_cf", "supervised", *(m for m in models if style.model_base(m) != "lstm")])
               + entries
               + ([(paper_handle(), style.PAPER_LABEL)] if drew_paper else []) + summary_entries("mean", "median"))
    figure_legend(fig, entries, ncols=5)
    return fig


# Every public fig_*/table_* builder refuses NaN, infinities, wrong-typed values and keys missing on
# one seed (uwm.schemas.value_problem) instead of drawing or averaging around them.
schemas.guard_module(globals())
