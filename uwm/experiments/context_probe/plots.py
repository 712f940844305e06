"""Experiment 03 · context probe (Fig. 4): its figures and tables (helpers shared by all in `uwm.plots`)."""
from __future__ import annotations

from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from ... import experiments, schemas, style
from ...plots import paper_numbers  # noqa: F401  (the notebook's shared cells)
from ...plots import (_categorical, _count_cell, _errorbar_points, _figure, _finite, _fmt_p,
    _get, _groups, _order, _params, _pm, _seeds, color, label, mean_std, MISSING, PAPER_STYLE,
    paper_vs_all)


# ============================================================================ 03 context probe

CONTEXT_ORDER = ("uwm", "lstm", "ortho", "gru", "mlp")


def welch_p(data: dict):
    """(t, p) of the UWM-vs-LSTM Welch test stored in the data (None when absent)."""
    w = _get(data, "welch", "uwm_vs_lstm", default={}) or {}
    return w.get("t"), w.get("p")


def fig4_context_probe(data: dict, paper: dict | None = None) -> Figure:
    """Fig. 4: held-out probe R² per model, per-seed points and the mean with its 95 % bootstrap CI; Welch p of UWM vs
    LSTM (from the data) over a bracket. paper: `paper_numbers()`; the paper's mean ± std of
    each model (id context_probe.MODEL) is drawn beside ours as a faint diamond."""
    paper = paper or {}
    drew_paper = False
    groups = _groups(data["rows"], "model")
    models = _order(groups, CONTEXT_ORDER)
    fig, (ax,) = _figure(style.COLUMN_WIDTH, 2.3)
    for i, m in enumerate(models):
        _errorbar_points(ax, i, [r.get("probe_r2") for r in groups[m]], color(m), width=0.6, bar=True)
        ref = paper.get(f"context_probe.{m}")
        if ref:
            ax.errorbar([i + 0.38], [ref[0]], yerr=[[ref[1] or 0.0], [ref[1] or 0.0]], fmt="none",
                        ecolor="#555555", elinewidth=0.6, alpha=0.6, capsize=1.5, zorder=5)
            ax.scatter([i + 0.38], [ref[0]], **PAPER_STYLE)
            drew_paper = True
    ax.axhline(0, color="black", lw=0.5)
    _categorical(ax, [label(m) for m in models])
    ax.set_ylabel("held-out probe R² (v, next step)")
    _, p = welch_p(data)
    if "uwm" in models and "lstm" in models:
        i, j = models.index("uwm"), models.index("lstm")
        tops = [0.0]
        for m in ("uwm", "lstm"):
            v = [r.get("probe_r2") for r in groups[m]]
            mu, sd = mean_std(v)
            tops += [_finite(v).max(), mu + (sd or 0.0)]
        lo, hi = ax.get_ylim()
        y = max(tops) + 0.05 * (hi - lo)
        ax.plot([i, i, j, j], [y - 0.02 * (hi - lo), y, y, y - 0.02 * (hi - lo)], color="black", lw=0.6)
        ax.text((i + j) / 2, y + 0.01 * (hi - lo), f"Welch p = {_fmt_p(p)}", ha="center", va="bottom")
        ax.set_ylim(lo, max(hi, y + 0.12 * (hi - lo)))
    n = len(_seeds(data))
    ax.set_title(f"mean, error bar 95 % bootstrap CI, {n} seeds", loc="right", fontsize=6)
    if drew_paper:
        ax.legend([Line2D([], [], ls="", marker="D", mfc="none", mec="#555555", alpha=0.6, ms=3.5)],
                  ["paper (Fig. 4)"], loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize=5.5)
    return fig


@paper_vs_all(experiments.PAPER_SEEDS_5)
def table_context_probe(data: dict):
    """Per model: probe R² mean ± std, seeds, parameter counts (total and per component)."""
    groups = _groups(data["rows"], "model")
    models = _order(groups, CONTEXT_ORDER)
    parts = _order([k for r in data["rows"] if isinstance(r.get("parameters"), dict)
                    for k in r["parameters"] if k != "total"], ())
    header = ["model", "probe R²", "seeds", "parameters"] + [f"{p} params" for p in parts]
    rows = []
    for m in models:
        rs = groups[m]
        rows.append([label(m), _pm([r.get("probe_r2") for r in rs]), str(len(rs)),
                     _count_cell([_params(r.get("parameters")) for r in rs])]
                    + [_count_cell([_get(r, "parameters", p) for r in rs]) for p in parts])
    return header, rows


def table_context_diagnostics(data: dict):
    """Why a context probe is low, per model: the trained and the untrained encoder's probe R² on
    v of the next step, probes of the current x and v, then the encoder-free token baselines."""
    groups = _groups(data["rows"], "model")
    header = ["encoder", "v next: trained", "v next: untrained", "x now", "v now"]
    rows = [[label(m)] + [_pm([r.get(k) for r in groups[m]]) for k in
                          ("probe_r2", "untrained_probe_r2", "probe_r2_x_now", "probe_r2_v_now")]
            for m in _order(groups, CONTEXT_ORDER)]
    names = {"last_1_tokens": "last observed token (one-hot)", "last_2_tokens": "last two observed tokens (one-hot)"}
    for key, value in (data.get("token_baselines") or {}).items():
        rows.append([f"no encoder: {names.get(key, key)}", _pm([value]), MISSING, MISSING, MISSING])
    return header, rows


# Every public fig_*/table_* builder refuses NaN, infinities, wrong-typed values and keys missing on
# one seed (uwm.schemas.value_problem) instead of drawing or averaging around them.
schemas.guard_module(globals())
