"""Shared plotting and table helpers of every experiment's `plots` module.

Each experiment's figures and tables live in `uwm/experiments/<name>/plots.py`: each ``fig_*``
function takes the loaded data dict of one experiment (``experiments.load``) and returns a
``matplotlib.figure.Figure`` built without pyplot: no global state, nothing shown, nothing
saved (notebooks save through ``uwm.style.save_figure``). Each ``table_*`` function returns
``(header, rows)`` of strings for ``uwm.style.write_table``. This module holds what they share:
display names and colours, the paper's reference markers, the error bars and bands, the
clipped linear and the log axes, the best cells of the paper's tables.

Rows in the data files are per seed (and per model / variant / condition); every mean ± std
is computed from them (sample std, ddof = 1), never read from a pre-averaged field. Table
cells give the 95 % bootstrap interval of the mean over seeds in brackets (`uwm.stats.interval`),
and the error bars of every plot are that interval; plots also show every seed's point. The
tables that match one of the paper's give each value column twice: on the paper's seeds and on
all seeds of the data.
A metric absent from every row shows as "—" in a table and is skipped in a plot; one
missing from some rows only, a non-number or a non-finite value raises (never dropped). Call
``style.apply()`` first so that the shared rcParams are in force.
"""
from __future__ import annotations

import functools
import math
import re

import numpy as np
from matplotlib.figure import Figure

from . import experiments, numbers, schemas, style
from . import stats as ustats


MISSING = "—"

# display names; unknown keys fall back to the key with spaces for underscores
LABELS = {
    "uwm": "UWM", "lstm": "LSTM", "gru": "GRU", "ortho": "Ortho-RNN", "mlp": "MLP",
    "lstm_mlp": "LSTM+MLP", "lstm_residual": "LSTM+residual", "supervised": "supervised",
    "uwm_cf": "UWM-CF", "lstm_cf": "LSTM-CF", "uwm_teacher": "UWM-TF",
    "teacher": "teacher-forced", "counterfactual": "counterfactual",
}
CONDITIONS = {
    "target": "target latent", "correct": "correct", "none": "no action",
    "shuffled_batch": "shuffled (batch)", "shuffled_time": "shuffled (time)", "wrong": "wrong",
    "reversed": "reversed", "base": "base (H1 = 0)", "negated": "negated",
}
MODEL_ORDER = ("uwm", "uwm_cf", "lstm", "lstm_cf", "lstm_mlp", "lstm_residual", "ortho", "gru",
               "mlp", "uwm_teacher", "supervised")
_LOG_FLOOR = 1e-17  # exact zeros drawn here on log axes


# --------------------------------------------------------------------------- data helpers

_num = numbers.number


def _get(d, *path, default=None):
    """d[p0][p1]…, accepting int or str keys ("5" for horizon 5); `default` when absent."""
    for p in path:
        if not isinstance(d, dict):
            return default
        if p in d:
            d = d[p]
        elif str(p) in d:
            d = d[str(p)]
        else:
            return default
    return d


_finite = functools.partial(numbers.values, missing="refuse")
"""Every value as a float array ([] when the metric is absent from every row); a value missing
from some rows only, a non-number or a non-finite number raises instead of being dropped."""
mean_std = functools.partial(numbers.mean_std, missing="refuse")
"""Mean and sample std of every value (`_finite`); std None below two values."""
_pm = functools.partial(numbers.pm, missing="refuse", interval=True)
"""A table cell: "mean ± std [95 % bootstrap interval]" of every value (`_finite`)."""


def _ci_err(v: np.ndarray, m: float) -> tuple[float, float]:
    """Error-bar lengths (below, above the mean) of the 95 % bootstrap interval; 0 without one."""
    iv = ustats.interval(v)
    if iv["low"] is None:
        return 0.0, 0.0
    return max(m - iv["low"], 0.0), max(iv["high"] - m, 0.0)


def paper_vs_all(paper_seeds=experiments.PAPER_SEEDS_3, keep: int = 1):
    """Decorator of a paper-matched table: every column after the first `keep` (the row labels)
    that holds a mean (or differs between the two seed sets) appears twice, on the paper's seeds
    and on all seeds of the data; rows are matched by their labels."""
    def wrap(fn):
        @functools.wraps(fn)
        def table(data: dict):
            header, rows = fn(data)
            seeds = ustats.file_seeds(data)
            paper = [s for s in paper_seeds if s in seeds]
            _, prows = fn(ustats.restrict(data, seeds, paper))
            by = {tuple(r[:keep]): r for r in prows}
            both = [by.get(tuple(r[:keep]), [MISSING] * len(r)) for r in rows]
            double = [any("±" in r[j] or r[j] != p[j] for r, p in zip(rows, both)) for j in range(len(header))]
            head, out = list(header[:keep]), [list(r[:keep]) for r in rows]
            for j in range(keep, len(header)):
                if double[j]:
                    head += [f"{header[j]} (paper's {len(paper)} seeds)", f"{header[j]} (all {len(seeds)} seeds)"]
                else:
                    head.append(header[j])
                for o, r, p in zip(out, rows, both):
                    o += [p[j], r[j]] if double[j] else [r[j]]
            return head, out
        table.paper_vs_all = True  # kept by functools.wraps through the value guard
        return table
    return wrap


def _sci(x, digits: int = 1) -> str:
    x = _num(x)
    return MISSING if math.isnan(x) else f"{x:.{digits}e}"


def _order(keys, preferred=MODEL_ORDER) -> list:
    """Unique keys, those in `preferred` first (in its order), the rest as they appear."""
    keys = list(dict.fromkeys(keys))
    pref = [k for k in preferred if k in keys]
    return pref + [k for k in keys if k not in pref]


def _groups(rows, key) -> dict:
    """{value of row[key]: [rows]} in order of appearance (key may be a tuple of keys)."""
    out: dict = {}
    for r in rows:
        k = tuple(r.get(x) for x in key) if isinstance(key, tuple) else r.get(key)
        out.setdefault(k, []).append(r)
    return out


def _mean_std_by(rows, key, *path) -> dict:
    """{group: (mean, std, per-seed values)} of the metric at `path` in each row."""
    out = {}
    for g, rs in _groups(rows, key).items():
        vals = [_get(r, *path) for r in rs]
        out[g] = (*mean_std(vals), vals)
    return out


def _params(p):
    """Total parameter count from an int or a {"total": …} dict."""
    return _get(p, "total") if isinstance(p, dict) else p


def _count_cell(values) -> str:
    vals = sorted({int(v) for v in values if v is not None})
    if not vals:
        return MISSING
    return str(vals[0]) if len(vals) == 1 else f"{vals[0]}–{vals[-1]}"


def _seeds(data) -> list:
    """The seeds of the rows (in the file's `seeds` order): what every "n seeds" label counts."""
    have = {r.get("seed") for r in data.get("rows", []) if isinstance(r, dict)}
    return [s for s in data.get("seeds") or [] if s in have] or sorted(have - {None})


VARIANTS = {"small_h1": "small H1", "online_future": "online sees future", "large_init": "large init",
            "mlp_head": "MLP head", "lr1e-3": "lr 1e-3", "lr3e-4": "lr 3e-4", "matched": "matched",
            "fed_random": "fed random actions"}
"""Display names of protocol / model suffixes (uwm_cf_large_init → "UWM-CF (large init)")."""


def label(key) -> str:
    key = str(key)
    if key in LABELS:
        return LABELS[key]
    m = re.fullmatch(r"lstm_cf_h(\d+)", key)
    if m:
        return f"LSTM-CF h = {m.group(1)}"
    for base in ("uwm_teacher", "uwm_cf", "lstm_cf"):  # longest first
        if key.startswith(base + "_"):
            rest = key[len(base) + 1:]
            return f"{LABELS[base]} ({VARIANTS.get(rest, rest.replace('_', ' '))})"
    return key.replace("_", " ")


PREDICTOR_LABELS = {"uwm": "UWM-JEPA", "uwm_orbit": "UWM-JEPA, orbit target", "lstm_matched": "MLP (LSTM-JEPA)",
                    "lie": "Lie-algebra", "transformer": "Transformer", "ssm": "diagonal SSM", "ode": "neural ODE"}
"""The models of notebooks 08 and 09 by predictor (every vector one is the matched LSTM-JEPA encoder)."""
PREDICTOR_COLORS = {"uwm": style.COLORS["uwm"], "uwm_orbit": style.COLORS["mlp"], "lstm_matched": style.COLORS["lstm"],
                    "lie": style.COLORS["gru"], "transformer": style.COLORS["ortho"],
                    "ssm": style.COLORS["lstm_residual"], "ode": style.COLORS["supervised"]}


def predictor_label(key) -> str:
    return PREDICTOR_LABELS.get(key, str(key))


def interval_cell(values) -> str:
    """"mean [low, high]" over seeds: the mean and its 95 % bootstrap interval (`uwm.stats`)."""
    iv = ustats.interval(values)
    if iv["mean"] is None:
        return numbers.MISSING
    return f"{numbers.fmt(iv['mean'])} {ustats.format_interval(iv, numbers.fmt)}".strip()


def cond_label(key) -> str:
    return CONDITIONS.get(key, str(key).replace("_", " "))


def color(key) -> str:
    """The model colour of `key` (uwm_cf → uwm, lstm_cf_h63 → lstm, …)."""
    key = str(key)
    if key in style.COLORS:
        return style.COLORS[key]
    for base in ("lstm_residual", "uwm", "lstm", "gru", "ortho", "mlp", "supervised"):
        if key.startswith(base):
            return style.COLORS[base]
    return style.COLORS["baseline"]


def _is_teacher(key) -> bool:
    return "teacher" in str(key)


def _fmt_lr(lr) -> str:
    m, e = f"{_num(lr):.0e}".split("e")
    return f"{m}e{int(e)}"


def _fmt_p(p) -> str:
    """A p-value as the prose and the audit print it (`numbers.fmt`); n/a when there is none."""
    p = _num(p)
    return "n/a" if math.isnan(p) else numbers.fmt(p)


def paper_numbers(ref_dir=None) -> dict:
    """{id: (value or mean, std or None)} of the paper's numbers, read from the committed
    `data/paper_reported.json` (never typed here); figures draw them as faint references."""
    from . import datafile, paths

    rows = datafile.load("paper_reported", paths.DATA if ref_dir is None else ref_dir).get("rows") or []
    out = {}
    for r in rows:
        v = r.get("mean", r.get("value")) if isinstance(r, dict) else None
        if isinstance(v, (int, float)) and not isinstance(v, bool):
            s = r.get("std")
            out[r.get("id")] = (float(v), float(s) if isinstance(s, (int, float)) else None)
    return out


PAPER_STYLE = dict(marker="D", s=14, facecolors="none", edgecolors="#555555", linewidths=0.7, alpha=0.6, zorder=5)
"""The paper's value: a faint open grey diamond, the same in every figure."""


TABLE_BEST = {
    "table1_action_controls": ("min", ("commutator",)),  # nearest the CF target; not the commutator row
    "table2_indicator": ("max", ("target latent", "majority")),  # blind rollouts only
    "table3_delta_r2": ("min", ()),  # lower ΔR² is better
}
"""The paper's tables set the best value of a column in bold: (which is best, first-cell
prefixes of the rows that do not compete)."""


def best_cells(name: str, header, rows) -> set:
    """(row, column) of the strictly best mean in each numeric column of table `name` (see
    TABLE_BEST; no cell when tied, as the paper leaves a constant column plain)."""
    if name not in TABLE_BEST:
        return set()
    rule, skip = TABLE_BEST[name]
    out = set()
    for j in range(1, len(header)):
        vals = {}
        for i, r in enumerate(rows):
            if str(r[0]).startswith(skip):
                continue
            m = re.match(r"^[+\-−]?(?:\d+\.?\d*|\.\d+)(?:[eE][+\-]?\d+)?", str(r[j]).strip())
            if m:
                vals[i] = float(m.group(0).replace("−", "-"))
        if len(vals) < 2:
            continue
        best = (min if rule == "min" else max)(vals.values())
        winners = [i for i, v in vals.items() if v == best]
        if len(winners) == 1:
            out.add((winners[0], j))
    return out


# --------------------------------------------------------------------------- plot helpers

def _figure(width, height, nrows=1, ncols=1, **kw):
    fig = Figure(figsize=(width, height), layout="constrained")
    axes = fig.subplots(nrows, ncols, squeeze=False, **kw)
    return fig, axes.ravel()


_panel = style.panel


def _offsets(n: int, width: float) -> np.ndarray:
    """Centres of n side-by-side items in a group of total `width` around 0."""
    return (np.arange(n) - (n - 1) / 2) * (width / max(n, 1))


def _errorbar_points(ax, x, values, col, width=0.5, bar=False, marker="o", hatch=None,
                     label=None, mean_size=4.5, lines_to=None):
    """Per-seed points (small, spread over `width`) and the mean with its 95 % bootstrap interval at x.

    bar: draw a light bar to the mean as well. Returns the mean (nan when no data)."""
    v = _finite(values)
    if v.size == 0:
        return math.nan
    m, s = mean_std(v)
    if bar:
        ax.bar(x, m, width=width, color=col, alpha=0.25 if hatch is None else 0.12,
               edgecolor=col, hatch=hatch, linewidth=0.6, label=label, zorder=1)
        label = None
    jit = _offsets(v.size, width * 0.6) if v.size > 1 else np.zeros(1)
    ax.scatter(x + jit, v, s=6, color=col, alpha=0.75, linewidths=0, zorder=3)
    face = "white" if hatch else col
    lo, hi = _ci_err(v, m)
    ax.errorbar([x], [m], yerr=[[lo], [hi]], fmt=marker, ms=mean_size, color=col,
                mfc=face, mec=col, capsize=2, elinewidth=0.8, capthick=0.8, label=label, zorder=4)
    return m


def _line_band(ax, ks, per_seed, col, label=None, ls="-", marker="o", offset=0.0, points=True):
    """Mean and 95 % bootstrap interval over seeds along k (per_seed: list of per-seed lists aligned with ks).
    points=False: a plain reference line of the means (no error bars, no seeds)."""
    arr = np.asarray([[_num(v) for v in row] for row in per_seed], float).reshape(-1, len(ks))
    if arr.size == 0:
        return arr
    x = np.asarray(ks, float) + offset
    means = np.array([mean_std(arr[:, j])[0] for j in range(len(ks))])
    err = np.array([_ci_err(_finite(arr[:, j]), means[j]) for j in range(len(ks))]).reshape(-1, 2).T
    if not points:
        ax.plot(x, means, color=col, ls=ls, marker=marker, ms=2.5, lw=0.8, alpha=0.8, label=label, zorder=2)
        return arr
    ax.errorbar(x, means, yerr=err, color=col, ls=ls, marker=marker, ms=3, capsize=2,
                elinewidth=0.7, label=label, zorder=3)
    for row in arr:
        ax.scatter(x, row, s=4, color=col, alpha=0.45, linewidths=0, zorder=2)
    return arr


def _clip_linear(ax, values, limit=3.0, hi_min=None) -> int:
    """Keep a linear y axis readable when some |values| exceed `limit` (a blind R² far below
    zero would flatten every other curve): the axis spans the values within ±limit, and the
    points beyond it are marked ▲/▼ on the edge, with their count and the extreme value per
    x position. Call after drawing. Returns the number of clipped points."""
    v = _finite(np.ravel(values))
    if not v.size or np.abs(v).max() <= limit:
        return 0
    inside = v[np.abs(v) <= limit]
    lo = min(0.0, inside.min()) if inside.size else -limit
    hi = max(hi_min if hi_min is not None else 0.0, inside.max()) if inside.size else limit
    pad = 0.12 * (hi - lo or 1.0)
    lo, hi = lo - pad, hi + pad
    ax.set_ylim(lo, hi)
    out: dict = {}
    for coll in ax.collections:
        offs = np.asarray(coll.get_offsets(), float).reshape(-1, 2)
        col = coll.get_facecolor()
        for x, y in offs:
            if np.isfinite(y) and not lo <= y <= hi:
                key = (round(float(x)), y > hi)
                out.setdefault(key, {"x": [], "y": [], "color": col[0] if len(col) else "black"})
                out[key]["x"].append(x)
                out[key]["y"].append(y)
    n = 0
    for (xk, up), g in sorted(out.items()):
        edge = hi if up else lo
        ax.scatter(g["x"], [edge] * len(g["x"]), marker="^" if up else "v", s=10, color="black",
                   clip_on=False, zorder=6, linewidths=0)
        extreme = max(g["y"]) if up else min(g["y"])
        ax.annotate(f"{len(g['y'])}× to {numbers.fmt(extreme)}", (xk, edge), xytext=(2.5, -4 if up else 4),
                    textcoords="offset points", ha="left", va="top" if up else "bottom", rotation=90,
                    fontsize=4.5, color="#444444", annotation_clip=False)
        n += len(g["y"])
    return n


def _log_axis(ax, which, lo, hi):
    """Log scale with plain-number ticks (1, 2, 5, 10, …) between lo and hi."""
    from matplotlib.ticker import FixedLocator, NullFormatter, ScalarFormatter

    getattr(ax, f"set_{which}scale")("log")
    getattr(ax, f"set_{which}lim")(lo, hi)
    ticks = [m * 10 ** e for e in range(-2, 5) for m in (1, 2, 5) if lo <= m * 10 ** e <= hi]
    axis = getattr(ax, f"{which}axis")
    axis.set_major_locator(FixedLocator(ticks))
    axis.set_major_formatter(ScalarFormatter())
    axis.set_minor_formatter(NullFormatter())


def _plain_log_labels(axis):
    """Plain numbers on a log axis: decades, and 2 and 5 times them as minor labels."""
    from matplotlib.ticker import FuncFormatter

    def fmt(v, _pos, minor=False):
        if v <= 0:
            return ""
        mant = round(v / 10 ** math.floor(math.log10(v) + 1e-9), 6)
        return f"{v:g}" if (mant in (2.0, 5.0) if minor else True) else ""

    axis.set_major_formatter(FuncFormatter(fmt))
    axis.set_minor_formatter(FuncFormatter(lambda v, p: fmt(v, p, minor=True)))


def _categorical(ax, labels, rotation=0):
    ax.set_xticks(range(len(labels)))
    ax.set_xticklabels(labels, rotation=rotation, ha="right" if rotation else "center")


def _horizon_axis(ax, ks):
    ax.set_xticks(list(ks))
    ax.set_xlabel("rollout horizon k")


def _indicator_acc(r, c):
    return _get(r, "target", "accuracy") if c == "target" else _get(r, "conditions", c, "accuracy")


# Every public fig_*/table_* builder refuses NaN, infinities, wrong-typed values and keys missing on
# one seed (uwm.schemas.value_problem) instead of drawing or averaging around them.
schemas.guard_module(globals())
