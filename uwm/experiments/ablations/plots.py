"""Experiment 06 · ablations (Tables S2 and S3): its figures and tables (helpers shared by all in `uwm.plots`)."""
from __future__ import annotations

import math

from matplotlib.figure import Figure
from matplotlib.patches import Patch

from ... import schemas, style
from ...plots import (_categorical, _clip_linear, _count_cell, _errorbar_points, _figure,
    _fmt_lr, _get, _groups, _indicator_acc, _num, _offsets, _order, _panel, _params, _pm, color,
    cond_label, label, mean_std, paper_vs_all)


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


def fig_s3_ablations(data: dict) -> Figure:
    """A, LSTM-CF tuning: target-latent and blind accuracies per (h, lr) with the majority line;
    B, supervised control, correct vs wrong actions; C, full-state probe, target vs blind R²."""
    fig, (a, b, c) = _figure(style.TEXT_WIDTH, 2.5, 1, 3, width_ratios=[1.6, 0.9, 1.1])
    cfgs = _tuning_configs(data)
    groups = _groups(data["rows"], ("hidden", "lr"))
    cols = ["target"] + _tuning_conditions(data)
    markers = "osvD^<>p"  # every model here is an LSTM-CF: conditions differ by marker
    offs = _offsets(len(cols), 0.8)
    for k, (cond, off) in enumerate(zip(cols, offs)):
        for i, cfg in enumerate(cfgs):
            _errorbar_points(a, i + off, [_indicator_acc(r, cond) for r in groups[cfg]],
                             "black" if cond == "target" else style.COLORS["lstm"],
                             width=0.8 / len(cols), marker=markers[k % len(markers)],
                             label=cond_label(cond) if i == 0 else None, mean_size=3)
    maj = mean_std([r.get("majority_accuracy") for r in data["rows"]])[0]
    if not math.isnan(maj):
        a.axhline(maj, color=style.COLORS["baseline"], ls="--", lw=0.8, label="majority class")
    _categorical(a, [tuning_label(*cfg).replace(", ", "\n") for cfg in cfgs])
    a.set_ylabel("indicator accuracy")
    a.legend(loc="upper left", ncols=3, fontsize=5.5)
    a.set_ylim(min(0.3, a.get_ylim()[0]), 1.15)
    _panel(a, "A", "LSTM-CF tuning")

    sup = _groups(data.get("supervised") or [], "hidden")
    hs = _order(sup, tuple(_get(data, "config", "supervised_hidden") or ()))
    for k, (cond, off) in enumerate(zip(("correct", "wrong"), _offsets(2, 0.6))):
        for i, h in enumerate(hs):
            _errorbar_points(b, i + off, [r.get(cond) for r in sup[h]], style.COLORS["supervised"],
                             width=0.3, bar=True, hatch=None if k == 0 else "///",
                             label=f"{cond} actions" if i == 0 else None, mean_size=3)
    _categorical(b, [f"h = {h}" for h in hs])
    b.set_ylim(0, 1.15)
    b.set_ylabel("accuracy")
    b.legend(loc="upper left", ncols=2, fontsize=5.5)
    _panel(b, "B", "supervised control")

    fs = _groups(data.get("full_state") or [], "model")
    models = _order(fs)
    keys = ("target_mean_r2", "blind_mean_r2")
    for k, (key, off) in enumerate(zip(keys, _offsets(2, 0.6))):
        for i, m in enumerate(models):
            _errorbar_points(c, i + off, [r.get(key) for r in fs[m]], color(m), width=0.3, bar=True,
                             hatch=None if k == 0 else "///", mean_size=3)
    c.axhline(0, color="black", lw=0.5)
    _categorical(c, [label(m).replace(" h", "\nh") for m in models])
    clipped = _clip_linear(c, [r.get(key) for rs in fs.values() for r in rs for key in keys], hi_min=1.0)
    c.set_ylabel("full-state probe mean R²" + (f"\n(▲▼: {clipped} seed values beyond the axis)" if clipped else ""))
    c.legend([Patch(facecolor="grey", alpha=0.4), Patch(facecolor="white", edgecolor="grey", hatch="///")],
             ["target latents", "blind rollout"], loc="upper center", bbox_to_anchor=(0.5, -0.25), fontsize=5.5,
             ncols=2)
    _panel(c, "C", "full-state probe")
    return fig


# Every public fig_*/table_* builder refuses NaN, infinities, wrong-typed values and keys missing on
# one seed (uwm.schemas.value_problem) instead of drawing or averaging around them.
schemas.guard_module(globals())
