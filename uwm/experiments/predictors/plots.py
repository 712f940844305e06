"""Experiment 08 · predictors (ours): its figure and tables (helpers shared by all in `uwm.plots`)."""
from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from ... import numbers, style
from ...plots import (categorical_axis, figure_legend, group_by, horizon_axis, indicator_horizon, indicator_label,
    interval_cell, lookup, model_entries, offsets, points, PREDICTOR_COLORS, PREDICTOR_LABELS, reference_handle,
    series, subplots, summary_entries, symlog_axis)

LABELS, COLORS = PREDICTOR_LABELS, PREDICTOR_COLORS
DELTA_K = ("1", "3", "5")
"""The horizons of the predictor table and figure (issue: ΔR² at k = 1, 3, 5)."""
INDICATOR_CONDITIONS = ("correct", "none", "wrong")


label = PREDICTOR_LABELS.get


def models(data: dict) -> list:
    return _models(data)


def _models(data: dict) -> list:
    return [m for m in data.get("models", []) if any(r.get("model") == m for r in data["rows"])]


def delta(rows, k) -> list:
    return [lookup(r, "delta_r2", k) for r in rows]


def accuracy(rows, condition) -> list:
    return [lookup(r, "conditions", condition, "accuracy") for r in rows]


def spectrum_share(r, k="5"):
    """The share of ‖ρ̂ − σ‖² that no unitary can remove (Theorem S1), at horizon k."""
    gap, hs = lookup(r, "spectrum_gap", k), lookup(r, "hs_sq", k)
    return None if gap is None or not hs else gap / hs


cell = interval_cell


def fig_predictors(data: dict) -> Figure:
    """A, ΔR² (teacher − blind probe R²) at k = 1, 3, 5 per predictor, under the rule of unbounded
    quantities (median, interquartile range, every seed, symlog axis: `style.UNBOUNDED_RULE`);
    B, indicator accuracy per action condition and predictor (mean, 95 % bootstrap interval, every
    seed), with the majority-class line."""
    fig, (a, b) = subplots(style.TEXT_WIDTH, 2.9, 1, 2, width_ratios=[1.0, 1.1])
    ms = _models(data)
    rows, ind = group_by(data["rows"], "model"), group_by(data.get("indicator", []), "model")
    ks = [int(k) for k in DELTA_K]
    offs = dict(zip(ms, offsets(len(ms), 1.3)))
    drawn = [series(a, ks, [[lookup(r, "delta_r2", str(k)) for k in ks] for r in rows.get(m, [])], m, how="median",
                    offset=offs[m]) for m in ms]
    a.axhline(0, **style.REFERENCE["zero"])
    horizon_axis(a, ks)
    a.set_xlim(min(ks) - 1, max(ks) + 1)
    symlog_axis(a, np.concatenate([d.ravel() for d in drawn]) if drawn else [0.0])
    a.set_ylabel(r"$\Delta R^2 = R^2_{\mathrm{teacher}} - R^2_{\mathrm{blind}}$")
    style.panel(a, "A", "information lost by blind rollout")
    offs = offsets(len(ms), 0.84)
    accs = []
    for j, c in enumerate(INDICATOR_CONDITIONS):
        for m, off in zip(ms, offs):
            v = accuracy(ind.get(m, []), c)
            accs += list(v)
            points(b, j + off, v, m, width=0.09, size=3.5)
    maj = numbers.mean_std([r.get("majority_accuracy") for r in data.get("indicator", [])])[0]
    entries = []
    if np.isfinite(maj):
        b.axhline(maj, **style.REFERENCE["majority"])
        entries.append((reference_handle("majority"), "majority class"))
        accs.append(maj)
    categorical_axis(b, [{"correct": "correct actions", "none": "no actions", "wrong": "wrong actions"}.get(c, c)
                     for c in INDICATOR_CONDITIONS])
    b.set_ylim(min(accs) - 0.03, max(accs) + 0.03)
    b.set_ylabel(indicator_label(indicator_horizon(data, "counterfactual", "passive")))
    style.panel(b, "B", "hidden-velocity indicator")
    figure_legend(fig, model_entries(ms, LABELS) + entries + summary_entries("mean", "median"), ncols=4)
    return fig


def table_predictors(data: dict):
    """Per predictor: parameters, ΔR² at k = 1, 3, 5, top-1 retrieval at k = 1 and indicator
    accuracy with correct / no / wrong actions, each mean [95 % interval] over seeds."""
    header = ["predictor", "parameters", *(f"ΔR² k={k}" for k in DELTA_K), "retrieval k=1",
              *(f"indicator, {c}" for c in INDICATOR_CONDITIONS)]
    rows, ind = group_by(data["rows"], "model"), group_by(data.get("indicator", []), "model")
    out = []
    for m in models(data):
        params = sorted({r["parameters"] for r in rows[m]})
        out.append([label(m), "/".join(str(p) for p in params),
                    *(cell(delta(rows[m], k)) for k in DELTA_K),
                    cell([lookup(r, "retrieval", "1") for r in rows[m]]),
                    *(cell(accuracy(ind.get(m, []), c)) for c in INDICATOR_CONDITIONS)])
    return header, out


def table_orbit(data: dict):
    """UWM-JEPA trained on the paper's target against Corollary S2's orbit-projected target:
    final loss, ΔR², the share of ‖ρ̂ − σ‖² no unitary can remove and ‖ρ̂ − σ‖² at k = 5,
    retrieval, indicator, ‖H1‖/‖H0‖ (action-free and counterfactual runs)."""
    rows, ind = group_by(data["rows"], "model"), group_by(data.get("indicator", []), "model")
    header = ["quantity", *(label(m) for m in ("uwm", "uwm_orbit"))]
    spec = [("final loss, action-free", lambda m: [r.get("final_loss") for r in rows.get(m, [])]),
            *((f"ΔR² k={k}", (lambda k: lambda m: delta(rows.get(m, []), k))(k)) for k in DELTA_K),
            ("no-unitary share of ‖ρ̂ − σ‖², k=5", lambda m: [spectrum_share(r) for r in rows.get(m, [])]),
            ("‖ρ̂ − σ‖², k=5", lambda m: [lookup(r, "hs_sq", "5") for r in rows.get(m, [])]),
            ("retrieval k=1", lambda m: [lookup(r, "retrieval", "1") for r in rows.get(m, [])]),
            ("final loss, counterfactual", lambda m: [r.get("final_loss") for r in ind.get(m, [])]),
            *((f"indicator, {c}", (lambda c: lambda m: accuracy(ind.get(m, []), c))(c))
              for c in INDICATOR_CONDITIONS),
            ("‖H1‖/‖H0‖, counterfactual", lambda m: [r.get("action_ratio") for r in ind.get(m, [])])]
    return header, [[name, *(cell(get(m)) for m in ("uwm", "uwm_orbit"))] for name, get in spec]
