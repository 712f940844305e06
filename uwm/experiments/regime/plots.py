"""Experiment `regime` (notebook 11): the fingerprint tables, the search's table and the figure
of log(ours / authors) per fingerprint and reading."""
from __future__ import annotations

import math

import numpy as np

from ... import numbers
from ... import plots as P
from ... import style

FINGERPRINTS = (
    # key, label, where it is read in an action-free ("uwm") or counterfactual ("uwm_cf") row
    ("purity", "joint purity tr ρ²", "uwm"),
    ("reduced_purity", "reduced purity tr ρ_S²", "uwm"),
    ("distance_to_mixed", "‖ρ − I/16‖_F", "uwm"),
    ("entropy", "joint entropy (nats)", "uwm"),
    ("reduced_entropy", "reduced entropy (nats)", "uwm"),
    ("hs30", "HS from start, step 30", "uwm_cf"),
    ("hs30_relative", "HS from start, step 30 / ‖ρ − I/16‖", "uwm_cf"),
    ("h0_norm", "‖H0‖_F", "uwm_cf"),
    ("h1_norm", "‖H1‖_F", "uwm_cf"),
    ("commutator_ratio", "‖[H0,H1]‖/(‖H0‖‖H1‖)", "uwm_cf"),
    ("commutator_ratio_authors", "‖[H0,H1]‖/(2‖H0‖‖H1‖), the authors' file's", "uwm_cf"),
    ("hs_correct", "HS to the CF target, correct actions", "uwm_cf"),
    ("hs_wrong_relative", "HS, wrong / correct actions", "uwm_cf"),
    ("effective_rank", "effective rank of context latents", "uwm"),
    ("retrieval_1", "top-1 retrieval k = 1, predictor", "uwm"),
    ("retrieval_no_predictor_1", "top-1 retrieval k = 1, context latent", "uwm"),
    ("teacher_r2_1", "teacher R², k = 1", "uwm"),
    ("teacher_r2_20", "teacher R², k = 20", "uwm"),
    ("teacher_r2_retention", "teacher R² k = 20 / k = 1", "uwm"),
)
"""Every fingerprint a table shows, in order."""


def _value(row: dict, key: str):
    """Fingerprint `key` of one row (ours or the authors'), or None where the row lacks it."""
    if key == "hs30":
        hs = row.get("hs_from_start")
        return hs[-1] if hs else row.get("hs30")
    if key == "hs30_relative":
        hs = row.get("hs_from_start_relative")
        return hs[-1] if hs else None
    if key == "hs_correct":
        return P.lookup(row, "hs", "correct", default=P.lookup(row, "hs_distance", "correct"))
    if key == "hs_wrong_relative":
        return P.lookup(row, "hs_relative", "wrong")
    if key.startswith("retrieval_no_predictor_"):
        return P.lookup(row, "retrieval_no_predictor", key.rsplit("_", 1)[1])
    if key.startswith("retrieval_"):
        return P.lookup(row, "retrieval", key.rsplit("_", 1)[1])
    if key == "teacher_r2_retention":
        t = row.get("teacher_r2")
        if t:
            return t["20"] / t["1"] if t["1"] > 0 else 0.0
        return row.get(key)
    if key.startswith("teacher_r2_"):
        return P.lookup(row, "teacher_r2", key.rsplit("_", 1)[1])
    return row.get(key)


def _rows(data, reading: str, model: str) -> list:
    return [r for r in data["rows"] if r["reading"] == reading and r["model"] == model]


def _cell(values) -> str:
    values = [v for v in values if v is not None]
    if not values:
        return P.MISSING
    return P.pm_cell(values) if len(values) > 1 else numbers.fmt(values[0])


def readings(data) -> list:
    return [r for r in ("default", "calibrated") if any(x["reading"] == r for x in data["rows"])]


def table_fingerprints(data):
    """Every fingerprint: the authors' value, then today's default and the calibrated reading
    (mean ± std over the reporting seeds), from this experiment's own runs."""
    header = ["fingerprint", "authors"] + [f"ours, {r} reading" for r in readings(data)]
    rows = []
    for key, lab, model in FINGERPRINTS:
        rows.append([lab, _cell([_value(data["authors"], key)])] +
                    [_cell([_value(r, key) for r in _rows(data, name, model)]) for name in readings(data)])
    return header, rows


def table_fingerprints_per_seed(data):
    """The objective's fingerprints and the state's scale, per reading and seed."""
    keys = ("purity", "reduced_purity", "distance_to_mixed", "effective_rank",
            "retrieval_no_predictor_1", "teacher_r2_retention")
    labels = dict((k, lab) for k, lab, _ in FINGERPRINTS)
    header = ["reading", "seed"] + [labels[k] for k in keys] + ["HS30 / ‖ρ − I/16‖ (CF)", "HS wrong / correct (CF)"]
    rows = [["authors", "mean"] + [numbers.fmt(_value(data["authors"], k)) for k in keys] +
            [numbers.fmt(_value(data["authors"], "hs30_relative")),
             numbers.fmt(_value(data["authors"], "hs_wrong_relative"))]]
    for name in readings(data):
        cf = {r["seed"]: r for r in _rows(data, name, "uwm_cf")}
        for r in _rows(data, name, "uwm"):
            c = cf.get(r["seed"], {})
            rows.append([name, str(r["seed"])] + [numbers.fmt(_value(r, k)) for k in keys] +
                        [numbers.fmt(_value(c, "hs30_relative")), numbers.fmt(_value(c, "hs_wrong_relative"))])
    return header, rows


def table_committed(data):
    """The fingerprints the committed data already record, per universe (mean over its seeds):
    today's experiments (ten reporting seeds) and the multiverse's universes (three)."""
    keys = ("purity", "hs30", "effective_rank", "retrieval_no_predictor_1", "teacher_r2_retention",
            "hs_correct", "hs_wrong_relative", "commutator_ratio_authors")
    labels = dict((k, lab) for k, lab, _ in FINGERPRINTS)
    header = ["universe", "seeds"] + [labels[k] for k in keys]
    rows = [["authors", "—"] + [numbers.fmt(_value(data["authors"], k)) for k in keys]]
    universes = list(dict.fromkeys(r["universe"] for r in data["committed"]))
    for u in universes:
        mine = [r for r in data["committed"] if r["universe"] == u and r["model"] in ("uwm", "uwm_cf")]
        seeds = sorted({r["seed"] for r in mine})
        cells = []
        for k in keys:
            vals = [_value(r, k) for r in mine if _value(r, k) is not None]
            cells.append(numbers.fmt(float(np.mean(vals))) if vals else P.MISSING)
        rows.append([u, str(len(seeds))] + cells)
    return header, rows


def table_search(data):
    """Every trial of the search: its reading, objective and whether it is within tolerance."""
    header = ["trial", "K(o)", "K init", "g_φ", "target head", "features ×", "lr", "τ", "τ schedule",
              "weight decay", "regulariser", "loss", "probe", "objective", "within ×2"]
    rows = []
    for t in data["trials"]:
        r = t["reading"]
        form = r["k_form"] + (f" κ={numbers.fmt(r['k_strength'])}" if r["k_form"] == "weak" else "")
        reg = r["regulariser"] + (f" ({numbers.fmt(r['reg_weight'])})" if r["regulariser"] != "ema_only" else "")
        obj = "diverged" if t["diverged"] else numbers.fmt(t["objective"])
        within = "—" if t["diverged"] else ("yes" if t["within_tolerance"] else "no")
        rows.append([str(t["number"]), form, P.sci(r["k_init_scale"]), r["head"], r["target_head"],
                     numbers.fmt(r["feature_scale"]), P.sci(r["lr"]), str(r["tau"]), r["tau_schedule"],
                     str(r.get("weight_decay", "—")), reg, r["loss_norm"], r["probe"], obj, within])
    return header, rows


FIGURE_KEYS = {
    "purity_excess": r"purity $\mathrm{tr}\,\rho^2 - 1/16$",
    "reduced_purity_excess": r"reduced purity $\mathrm{tr}\,\rho_S^2 - 1/8$",
    "hs30_relative": r"HS at step 30 / $\|\rho - I/16\|_F$", "effective_rank": "effective rank",
    "retrieval_no_predictor_1": "retrieval $k = 1$, no predictor",
    "teacher_r2_retention": r"teacher $R^2$, $k = 20$ / $k = 1$",
    "hs_correct": "HS to CF target, correct actions",
    "hs_wrong_relative": "HS, wrong / correct actions", "h0_norm": r"$\|H_0\|_F$",
    "h1_norm": r"$\|H_1\|_F$",
    "commutator_ratio_authors": r"$\|[H_0,H_1]\| / (2\|H_0\|\|H_1\|)$",
}
"""The fingerprints of the figure: the objective's six first, then the counterfactual model's."""
_MODEL = {k: m for k, _, m in FINGERPRINTS}
_MODEL.update(purity_excess="uwm", reduced_purity_excess="uwm")


def _fp(row: dict, key: str):
    if key == "purity_excess":
        v = _value(row, "purity")
        return None if v is None else v - 1 / 16
    if key == "reduced_purity_excess":
        v = _value(row, "reduced_purity")
        return None if v is None else v - 1 / 8
    return _value(row, key)


def log10_ratios(data, rows) -> dict:
    """{fingerprint: log10(mean ours / authors)}, ours read from the rows of the fingerprint's
    model (`FINGERPRINTS`), or from the other model's where those lack it (the committed data)."""
    out = {}
    for k in FIGURE_KEYS:
        mine = [r for r in rows if r["model"] == _MODEL[k] and _fp(r, k) is not None] or \
               [r for r in rows if _fp(r, k) is not None]
        theirs = _fp(data["authors"], k)
        if not mine or theirs is None:
            continue
        ours = float(np.mean([_fp(r, k) for r in mine]))
        if ours > 0 and theirs > 0:
            out[k] = math.log10(ours / theirs)
    return out


def series(data) -> list:
    """(label, log10 ratios) for each reading, then each universe of the committed data."""
    out = [(f"{name} reading", log10_ratios(data, [r for r in data["rows"] if r["reading"] == name]))
           for name in readings(data)]
    for u in dict.fromkeys(r["universe"] for r in data["committed"]):
        out.append((f"committed: {u}", log10_ratios(data, [r for r in data["committed"] if r["universe"] == u])))
    return out


def fig_regime(data):
    """log10(ours / authors) per fingerprint (rows) for each reading (large markers) and each
    universe of the committed data (small grey markers); the grey band is the pre-registered
    factor 2."""
    lines = series(data)
    keys = list(FIGURE_KEYS)
    fig, (ax,) = P.subplots(style.TEXT_WIDTH, 0.3 * len(keys) + 1.0)
    ax.axvspan(-math.log10(2), math.log10(2), color=style.GREYS["band"], lw=0, zorder=0, label="within a factor 2")
    ax.axvline(0, color=style.GREYS["dark"], lw=0.8)
    # both readings are UWM-JEPA, so both in its colour and marker; the calibrated one is ringed
    # in ink (a diamond is the paper's value everywhere else, an open marker a teacher-forced model)
    uwm = style.model_style("uwm")
    readings_drawn = {"default reading": dict(s=22, edgecolors="none"),
                      "calibrated reading": dict(s=34, edgecolors=style.GREYS["ink"], linewidths=1.2)}
    first_committed = True
    for lab, ratios in lines:
        pts = [(ratios[k], j) for j, k in enumerate(keys) if k in ratios]
        if not pts:
            continue
        if lab in readings_drawn:
            style.tag(ax.scatter([a for a, _ in pts], [b for _, b in pts], zorder=3, marker=uwm["marker"],
                                 color=uwm["color"], label=f"UWM-JEPA, {lab}" + (" (ringed)" if "calibrated" in lab else ""),
                                 **readings_drawn[lab]), "uwm")
        else:
            ax.scatter([a for a, _ in pts], [b + 0.25 for _, b in pts], s=6, zorder=2, marker="|",
                       color=style.GREYS["mid"], label="committed data, each universe" if first_committed else None)
            first_committed = False
    ax.set_yticks(range(len(keys)))
    ax.set_yticklabels([FIGURE_KEYS[k] for k in keys])
    ax.invert_yaxis()
    ax.set_xlabel(r"$\log_{10}$(ours / authors)")
    ax.legend(loc="lower right", frameon=False)
    return fig
