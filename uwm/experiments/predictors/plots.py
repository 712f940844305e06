"""Experiment 08 · predictors (ours): its figure and tables (helpers shared by all in `uwm.plots`)."""
from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from ... import numbers, style
from ...plots import (PREDICTOR_COLORS, PREDICTOR_LABELS, _categorical, _clip_linear, _errorbar_points, _figure,
                      _get, _groups, _offsets, _panel, interval_cell)

LABELS, COLORS = PREDICTOR_LABELS, PREDICTOR_COLORS
DELTA_K = ("1", "3", "5")
DELTA_LIMIT = 3.0
"""ΔR² beyond ±3 (a blind R² far below zero) is drawn clipped at the axis edge, with its count."""
"""The horizons of the predictor table and figure (issue: ΔR² at k = 1, 3, 5)."""
INDICATOR_CONDITIONS = ("correct", "none", "wrong")
_K_MARKERS = {"1": "o", "3": "s", "5": "^"}


label = PREDICTOR_LABELS.get


def models(data: dict) -> list:
    return [m for m in data.get("models", []) if any(r.get("model") == m for r in data["rows"])]


def delta(rows, k) -> list:
    return [_get(r, "delta_r2", k) for r in rows]


def accuracy(rows, condition) -> list:
    return [_get(r, "conditions", condition, "accuracy") for r in rows]


def spectrum_share(r, k="5"):
    """The share of ‖ρ̂ − σ‖² that no unitary can remove (Theorem S1), at horizon k."""
    gap, hs = _get(r, "spectrum_gap", k), _get(r, "hs_sq", k)
    return None if gap is None or not hs else gap / hs


cell = interval_cell


def fig_predictors(data: dict) -> Figure:
    """A, ΔR² (teacher − blind probe R²) at k = 1, 3, 5 per predictor; B, indicator accuracy per
    action condition per predictor, with the majority-class line. Points are seeds, markers the
    mean with its 95 % bootstrap interval."""
    fig, (a, b) = _figure(style.TEXT_WIDTH, 2.8, 1, 2)
    ms = models(data)
    rows, ind = _groups(data["rows"], "model"), _groups(data.get("indicator", []), "model")
    offs = _offsets(len(DELTA_K), 0.6)
    drawn = []
    for i, m in enumerate(ms):
        for k, off in zip(DELTA_K, offs):
            values = delta(rows.get(m, []), k)
            _errorbar_points(a, i + off, values, COLORS.get(m, "#999999"), width=0.18,
                             marker=_K_MARKERS[k], mean_size=3.5)
            drawn += values
    a.axhline(0, color=style.COLORS["baseline"], lw=0.6, ls=":")
    _categorical(a, [label(m) for m in ms], rotation=35)
    _clip_linear(a, drawn, limit=DELTA_LIMIT)
    a.set_ylabel("ΔR² = R²(teacher) − R²(blind)")
    a.legend([Line2D([], [], ls="", marker=_K_MARKERS[k], color="#555555", ms=3.5) for k in DELTA_K],
             [f"k = {k}" for k in DELTA_K], loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize=5.5)
    _panel(a, "A", "information lost by blind rollout")
    offs = _offsets(len(INDICATOR_CONDITIONS), 0.66)
    hatches = {"correct": None, "none": "///", "wrong": "..."}
    for i, m in enumerate(ms):
        for c, off in zip(INDICATOR_CONDITIONS, offs):
            _errorbar_points(b, i + off, accuracy(ind.get(m, []), c), COLORS.get(m, "#999999"), width=0.2,
                             bar=True, hatch=hatches[c], label=c if i == 0 else None, mean_size=3)
    maj = numbers.mean_std([r.get("majority_accuracy") for r in data.get("indicator", [])])[0]
    if np.isfinite(maj):
        b.axhline(maj, color="black", ls="--", lw=0.8, label="majority class")
    _categorical(b, [label(m) for m in ms], rotation=35)
    b.set_ylim(0, 1.02)
    b.set_ylabel("accuracy on 1[v(t+K) > 0]")
    b.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize=5.5, title="actions", title_fontsize=5.5)
    _panel(b, "B", "hidden-velocity indicator")
    return fig


def table_predictors(data: dict):
    """Per predictor: parameters, ΔR² at k = 1, 3, 5, top-1 retrieval at k = 1 and indicator
    accuracy with correct / no / wrong actions, each mean [95 % interval] over seeds."""
    header = ["predictor", "parameters", *(f"ΔR² k={k}" for k in DELTA_K), "retrieval k=1",
              *(f"indicator, {c}" for c in INDICATOR_CONDITIONS)]
    rows, ind = _groups(data["rows"], "model"), _groups(data.get("indicator", []), "model")
    out = []
    for m in models(data):
        params = sorted({r["parameters"] for r in rows[m]})
        out.append([label(m), "/".join(str(p) for p in params),
                    *(cell(delta(rows[m], k)) for k in DELTA_K),
                    cell([_get(r, "retrieval", "1") for r in rows[m]]),
                    *(cell(accuracy(ind.get(m, []), c)) for c in INDICATOR_CONDITIONS)])
    return header, out


def table_orbit(data: dict):
    """UWM-JEPA trained on the paper's target against Corollary S2's orbit-projected target:
    final loss, ΔR², the share of ‖ρ̂ − σ‖² no unitary can remove and ‖ρ̂ − σ‖² at k = 5,
    retrieval, indicator, ‖H1‖/‖H0‖ (action-free and counterfactual runs)."""
    rows, ind = _groups(data["rows"], "model"), _groups(data.get("indicator", []), "model")
    header = ["quantity", *(label(m) for m in ("uwm", "uwm_orbit"))]
    spec = [("final loss, action-free", lambda m: [r.get("final_loss") for r in rows.get(m, [])]),
            *((f"ΔR² k={k}", (lambda k: lambda m: delta(rows.get(m, []), k))(k)) for k in DELTA_K),
            ("no-unitary share of ‖ρ̂ − σ‖², k=5", lambda m: [spectrum_share(r) for r in rows.get(m, [])]),
            ("‖ρ̂ − σ‖², k=5", lambda m: [_get(r, "hs_sq", "5") for r in rows.get(m, [])]),
            ("retrieval k=1", lambda m: [_get(r, "retrieval", "1") for r in rows.get(m, [])]),
            ("final loss, counterfactual", lambda m: [r.get("final_loss") for r in ind.get(m, [])]),
            *((f"indicator, {c}", (lambda c: lambda m: accuracy(ind.get(m, []), c))(c))
              for c in INDICATOR_CONDITIONS),
            ("‖H1‖/‖H0‖, counterfactual", lambda m: [r.get("action_ratio") for r in ind.get(m, [])])]
    return header, [[name, *(cell(get(m)) for m in ("uwm", "uwm_orbit"))] for name, get in spec]
