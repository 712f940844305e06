"""Shared plotting and table helpers of every experiment's `plots` module.

Each experiment's figures and tables live in `uwm/experiments/<name>/plots.py`: each ``fig_*``
function takes the loaded data dict of one experiment (``experiments.load``) and returns a
``matplotlib.figure.Figure`` built without pyplot: no global state, nothing shown, nothing
saved (notebooks save through ``uwm.style.save_figure``). Each ``table_*`` function returns
``(header, rows)`` of strings for ``uwm.style.write_table``. This module holds what they share:
display names, the drawing of a model (`uwm.style`'s table: colour, marker, fill), the seeds
and their summary, the paper's values, the one legend per figure, the axes of unbounded
quantities (`style.UNBOUNDED_RULE`), the best cells of the paper's tables.

Rows in the data files are per seed (and per model / variant / condition); every mean ± std
is computed from them (sample std, ddof = 1), never read from a pre-averaged field. Table
cells give the 95 % bootstrap interval of the mean over seeds in brackets (`uwm.stats.interval`),
and the error bars of a plot are that interval (`style.MEAN_LABEL`), except on the unbounded
ΔR² and blind-rollout R², where they are the interquartile range around the median
(`style.MEDIAN_LABEL`); plots also show every seed's point. The
tables that match one of the paper's give each value column twice: on the paper's seeds and on
all seeds of the data.
A metric absent from every row shows as "—" in a table and is skipped in a plot; one
missing from some rows only, a non-number or a non-finite value raises (never dropped), and
every builder that takes a data file's dict is decorated ``@schemas.guarded``, which refuses
such a file before drawing. Call ``style.apply()`` first so that the shared rcParams are in force.
"""
from __future__ import annotations

import functools
import math
import re
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from . import numbers, profiles, schemas, style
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
LOG_FLOOR = 1e-17  # exact zeros drawn here on log axes


# --------------------------------------------------------------------------- data helpers

_num = numbers.number


def lookup(d, *path, default=None):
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


finite_values = functools.partial(numbers.values, missing="refuse")
"""Every value as a float array ([] when the metric is absent from every row); a value missing
from some rows only, a non-number or a non-finite number raises instead of being dropped."""
mean_std = functools.partial(numbers.mean_std, missing="refuse")
"""Mean and sample std of every value (`finite_values`); std None below two values."""
pm_cell = functools.partial(numbers.pm, missing="refuse", interval=True)
"""A table cell: "mean ± std [95 % bootstrap interval]" of every value (`finite_values`)."""


def paper_vs_all(paper_seeds=profiles.PAPER_SEEDS_3, keep: int = 1):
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


def sci(x, digits: int = 1) -> str:
    """`x` in scientific notation with `digits` decimals ("1.2e-05"), "—" for a missing value."""
    x = _num(x)
    return MISSING if math.isnan(x) else f"{x:.{digits}e}"


def preferred_order(keys, preferred=MODEL_ORDER) -> list:
    """Unique keys, those in `preferred` first (in its order), the rest as they appear."""
    keys = list(dict.fromkeys(keys))
    pref = [k for k in preferred if k in keys]
    return pref + [k for k in keys if k not in pref]


def group_by(rows, key) -> dict:
    """{value of row[key]: [rows]} in order of appearance (key may be a tuple of keys)."""
    out: dict = {}
    for r in rows:
        k = tuple(r.get(x) for x in key) if isinstance(key, tuple) else r.get(key)
        out.setdefault(k, []).append(r)
    return out


def parameter_count(p):
    """Total parameter count from an int or a {"total": …} dict."""
    return lookup(p, "total") if isinstance(p, dict) else p


def count_cell(values) -> str:
    """A table cell of counts (parameters, latent sizes): the one value, or "lowest–highest"."""
    vals = sorted({int(v) for v in values if v is not None})
    if not vals:
        return MISSING
    return str(vals[0]) if len(vals) == 1 else f"{vals[0]}–{vals[-1]}"


@schemas.unguarded("it reads the seeds only; captions and guarded builders call it")
def row_seeds(data) -> list:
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
PREDICTOR_COLORS = {k: style.model_style(k)["color"] for k in PREDICTOR_LABELS}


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
    """The model colour of `key` (uwm_cf → uwm, lstm_cf_h63 → lstm, …; grey for no model)."""
    return style.model_style(key)["color"]


def fmt_lr(lr) -> str:
    """A learning rate as a configuration names it: "1e-3", "3e-4"."""
    m, e = f"{_num(lr):.0e}".split("e")
    return f"{m}e{int(e)}"


def fmt_p(p) -> str:
    """A p-value as the prose and the audit print it (`numbers.fmt`); n/a when there is none."""
    p = _num(p)
    return "n/a" if math.isnan(p) else numbers.fmt(p)


def paper_numbers(ref_dir=None) -> dict:
    """{id: (value or mean, std or None)} of the paper's numbers, read from the committed
    `data/paper_reported.json` (never typed here); figures draw them as grey diamonds."""
    from . import paths

    path = (paths.DATA if ref_dir is None else Path(ref_dir)) / "paper_reported.json"
    stamp = path.stat().st_mtime_ns if path.exists() else None
    return dict(_paper_numbers(str(path.parent), stamp))


@functools.lru_cache(maxsize=8)
def _paper_numbers(ref_dir: str, _stamp) -> dict:
    """The file read once per version (its modification time): every figure asks for it."""
    from . import datafile

    rows = datafile.load("paper_reported", ref_dir).get("rows") or []
    out = {}
    for r in rows:
        v = r.get("mean", r.get("value")) if isinstance(r, dict) else None
        if isinstance(v, (int, float)) and not isinstance(v, bool):
            s = r.get("std")
            out[r.get("id")] = (float(v), float(s) if isinstance(s, (int, float)) else None)
    return out


def committed_paper(paper):
    """`paper` as given, or the committed paper numbers when it is None (`paper_numbers`): every
    figure draws the paper's values unless told otherwise (an empty dict draws none)."""
    return paper_numbers() if paper is None else paper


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

def subplots(width, height, nrows=1, ncols=1, **kw):
    """A figure of `width` × `height` inches (constrained layout, no pyplot) and its grid of axes,
    as a flat array; `kw` goes to `Figure.subplots` (width_ratios, sharey, …)."""
    fig = Figure(figsize=(width, height), layout="constrained")
    axes = fig.subplots(nrows, ncols, squeeze=False, **kw)
    return fig, axes.ravel()


def offsets(n: int, width: float) -> np.ndarray:
    """Centres of n side-by-side items in a group of total `width` around 0."""
    return (np.arange(n) - (n - 1) / 2) * (width / max(n, 1))


def summary(values, how: str = "mean") -> tuple[float, float, float]:
    """(centre, low, high) of the seeds: the mean and its 95 % bootstrap interval (`uwm.stats`),
    or the median and the interquartile range (how="median", the unbounded quantities)."""
    v = finite_values(values)
    if v.size == 0:
        return math.nan, math.nan, math.nan
    if how == "median":
        q1, med, q3 = np.percentile(v, [25, 50, 75])
        return float(med), float(q1), float(q3)
    m = mean_std(v)[0]
    iv = ustats.interval(v)
    if iv["low"] is None:
        return m, m, m
    return m, min(iv["low"], m), max(iv["high"], m)


def _seed_kw(key, size=7.0):
    st = style.model_style(key)
    return dict(s=size, marker=st["marker"], facecolors=st["face"], edgecolors=st["color"],
                linewidths=0.5 if not st["filled"] else 0.0, alpha=0.55, zorder=3)


def _summary_kw(key, size=4.5):
    st = style.model_style(key)
    return dict(fmt=st["marker"], ms=size, color=st["color"], mfc=st["face"], mec=st["color"],
                mew=0.8, capsize=1.5, elinewidth=0.8, capthick=0.8, zorder=4)


def points(ax, x, values, key, width=0.5, how="mean", size=4.5, seeds=True, horizontal=False):
    """Model `key` at x: every seed (small, spread over `width`) and the summary with its bar
    (`summary`): its colour, marker and fill from the style table, every artist tagged as the
    model's. horizontal: values along x at position y = x. Returns the centre (nan: no data)."""
    v = finite_values(values)
    if v.size == 0:
        return math.nan
    c, lo, hi = summary(v, how)
    if seeds:
        jit = offsets(v.size, width * 0.6) if v.size > 1 else np.zeros(1)
        xy = (v, x + jit) if horizontal else (x + jit, v)
        style.tag(ax.scatter(*xy, **_seed_kw(key)), key)
    err = [[c - lo], [hi - c]]
    kw = dict(xerr=err) if horizontal else dict(yerr=err)
    style.tag(ax.errorbar(*(([c], [x]) if horizontal else ([x], [c])), **kw, **_summary_kw(key, size)), key)
    return c


def series(ax, ks, per_seed, key, how="mean", ls="-", offset=0.0, seeds=True, summary_bars=True, lw=1.0):
    """Model `key` along k: its summary per k joined by a line (style `ls`), with bars, and every
    seed (per_seed: one list per seed aligned with ks). Returns the (seeds × ks) array."""
    arr = np.asarray([[_num(v) for v in row] for row in per_seed], float).reshape(-1, len(ks))
    if arr.size == 0:
        return arr
    x = np.asarray(ks, float) + offset
    stats = np.array([summary(arr[:, j], how) for j in range(len(ks))]).reshape(-1, 3)
    kw = _summary_kw(key, 3.5)
    if not summary_bars:
        st = style.model_style(key)
        style.tag(ax.plot(x, stats[:, 0], color=st["color"], ls=ls, lw=0.8, marker=st["marker"], ms=2.5,
                          mfc=st["face"], mec=st["color"], zorder=2), key)
        return arr
    style.tag(ax.errorbar(x, stats[:, 0], yerr=[stats[:, 0] - stats[:, 1], stats[:, 2] - stats[:, 0]],
                          ls=ls, lw=lw, **kw), key)
    if seeds:
        for row in arr:
            style.tag(ax.scatter(x, row, **_seed_kw(key, 5.0)), key)
    return arr


def paper_point(ax, x, ref, horizontal=False, offset=0.0):
    """The paper's value `ref` = (mean, sd or None) at x (+ offset): the grey diamond with its
    sd as a bar, the same in every figure (`style.PAPER`). Nothing when ref is None."""
    if not ref:
        return False
    m, sd = ref
    err = None if not sd else [[sd], [sd]]
    pos = x + offset
    if horizontal:
        ax.errorbar([m], [pos], xerr=err, **style.PAPER)
    else:
        ax.errorbar([pos], [m], yerr=err, **style.PAPER)
    return True


# --------------------------------------------------------------------------- the legend

def model_handle(key, size=4.5):
    from matplotlib.lines import Line2D

    st = style.model_style(key)
    return Line2D([], [], ls="none", marker=st["marker"], ms=size, color=st["color"], mfc=st["face"],
                  mec=st["color"], mew=0.8, gid=style.gid(key))


def line_handle(key, ls="-", marker=True):
    """A model's line (style `ls`): a curve of model `key` (with its marker, unless marker=False)."""
    from matplotlib.lines import Line2D

    st = style.model_style(key)
    return Line2D([], [], color=st["color"], ls=ls, lw=1.0, marker=st["marker"] if marker else "None", ms=3,
                  mfc=st["face"], mec=st["color"], gid=style.gid(key))


def reference_handle(kind):
    from matplotlib.lines import Line2D

    return Line2D([], [], **style.REFERENCE[kind])


def condition_handle(ls, color=None):
    """A condition of a model told apart by line style (drawn grey in the legend)."""
    from matplotlib.lines import Line2D

    return Line2D([], [], color=color or style.GREYS["dark"], ls=ls, lw=1.0)


def band_handle():
    from matplotlib.patches import Patch

    return Patch(facecolor=style.BAND["color"], edgecolor="none")


def paper_handle():
    from matplotlib.lines import Line2D

    kw = {k: v for k, v in style.PAPER.items() if k in ("marker", "ms", "mfc", "mec", "mew", "color")}
    bar = Line2D([], [], ls="none", marker="|", ms=8, mew=0.8, color=style.GREYS["mid"])
    return (bar, Line2D([], [], ls="none", **kw))


def summary_handle(how="mean"):
    """Our error bar, grey: the mean with its 95 % BCa interval, or the median with its IQR."""
    from matplotlib.lines import Line2D

    g = style.GREYS["dark"]
    return (Line2D([], [], ls="none", marker="|", ms=8, mew=0.8, color=g),
            Line2D([], [], ls="none", marker="o", ms=4, color=g))


def seed_handle():
    from matplotlib.lines import Line2D

    return Line2D([], [], ls="none", marker="o", ms=2.5, color=style.GREYS["mid"], alpha=0.7)


def summary_entries(*hows) -> list:
    """Legend entries saying what the seeds and the error bars are."""
    out = [(seed_handle(), style.SEED_LABEL)]
    for how in hows:
        out.append((summary_handle(how), style.MEAN_LABEL if how == "mean" else style.MEDIAN_LABEL))
    return out


def in_style_order(keys) -> list:
    """Model keys in the style table's order (the legend order of every figure), filled before open."""
    rank = {m: i for i, m in enumerate(style.MODEL_ORDER)}
    return sorted(dict.fromkeys(keys), key=lambda k: (rank.get(style.model_base(k), len(rank)), style.is_teacher(k)))


def model_entries(keys, name=None) -> list:
    """(handle, label) of each model key, in the style table's order (filled before open);
    name: key -> label (`label` by default), or a dict."""
    name = name or label
    get = name.get if isinstance(name, dict) else name
    return [(model_handle(k), get(k)) for k in in_style_order(keys)]


def figure_legend(fig, entries, ncols=None):
    """The figure's one legend, always in the same place: under the panels, centred. `entries`:
    (handle, label) pairs, models first (`model_entries`), then references and error bars."""
    from matplotlib.legend_handler import HandlerTuple

    seen, handles, labels = set(), [], []
    for h, lab in entries:
        if lab not in seen:
            seen.add(lab)
            handles.append(h)
            labels.append(lab)
    if not handles:
        return None
    return fig.legend(handles, labels, loc="outside lower center", ncols=ncols or min(len(handles), 4),
                      handler_map={tuple: HandlerTuple(ndivide=1, pad=0)}, borderaxespad=0.2,
                      handletextpad=0.5)


# --------------------------------------------------------------------------- axes

def symlog_axis(ax, values, which="y", include=(0.0,)):
    """The axis of an unbounded quantity (`style.UNBOUNDED_RULE`): symmetric log, linear within
    ±1, spanning every value (nothing clipped); ticks at plain numbers within ±1, at decades
    (10², 10⁴, … when there are many) beyond."""
    from matplotlib.ticker import FixedLocator, FuncFormatter, MaxNLocator, NullLocator

    v = np.concatenate([finite_values(np.ravel(values)), np.asarray(include, float)])
    lo, hi = float(v.min()), float(v.max())
    # the linear part (±1, where the paper's values and most seeds lie) keeps about a third of the
    # axis however many decades the outliers add
    decades = sum(math.log10(abs(x)) for x in (lo, hi) if abs(x) > 1)
    lin = max(1.0, decades / 2) / (1 - 0.1)  # matplotlib's linscale, in display decades
    getattr(ax, f"set_{which}scale")("symlog", linthresh=1.0, linscale=lin * 0.9)

    def t(x):  # the symlog transform, in display decades
        return np.sign(x) * (np.log10(np.maximum(np.abs(x), 1.0)) + lin * np.minimum(np.abs(x), 1.0))

    def inv(y):
        return float(np.sign(y) * (abs(y) / lin if abs(y) <= lin else 10 ** (abs(y) - lin)))

    tlo, thi = float(t(lo)), float(t(hi))
    pad = 0.06 * max(thi - tlo, 0.2)
    lims = inv(tlo - pad), inv(thi + pad)
    getattr(ax, f"set_{which}lim")(*lims)
    beyond = lims[0] < -1 or lims[1] > 1
    if beyond:
        ticks = [x for x in (-1.0, -0.5, 0.0, 0.5, 1.0) if lims[0] <= x <= lims[1]]
        decades = 0
        for sign, edge in ((1, lims[1]), (-1, lims[0])):
            top = int(math.floor(math.log10(abs(edge)))) if abs(edge) >= 10 else 0
            decades += top
            step = max(1, math.ceil(top / 4))
            ticks += [sign * 10.0 ** e for e in range(step, top + 1, step)]
        if lin < 2:  # a thin linear part: ±0.5 would crowd 0 and ±1
            ticks = [x for x in ticks if abs(x) != 0.5]
    else:
        ticks = [x for x in MaxNLocator(nbins=5, steps=[1, 2, 2.5, 5, 10]).tick_values(*lims)
                 if lims[0] <= x <= lims[1]]

    def fmt(x, _pos):
        if abs(x) <= 1:
            return "0" if x == 0 else f"{x:g}".replace("-", "−")
        return decade_label(x)

    axis = getattr(ax, f"{which}axis")
    axis.set_major_locator(FixedLocator(sorted(set(ticks))))
    axis.set_major_formatter(FuncFormatter(fmt))
    axis.set_minor_locator(NullLocator())


_SUPERSCRIPT = str.maketrans("-0123456789", "⁻⁰¹²³⁴⁵⁶⁷⁸⁹")


def decade_label(x, _pos=None) -> str:
    """"10⁶", "−10³", "1": a power of ten as a tick label (superscript digits, no mathtext to parse)."""
    if x == 0:
        return "0"
    e = int(round(math.log10(abs(x))))
    text = "1" if e == 0 else "10" if e == 1 else "10" + str(e).translate(_SUPERSCRIPT)
    return ("−" if x < 0 else "") + text


def decade_axis(ax, which="y", every=None, lo=None, hi=None, anchor="top"):
    """A log axis labelled at decades ($10^{n}$, every `every`-th one when the span is wide, about
    five labels) and no minor ticks (hundreds of them cost a render and say nothing)."""
    from matplotlib.ticker import FixedLocator, FuncFormatter, NullLocator

    getattr(ax, f"set_{which}scale")("log")
    if lo is not None:
        getattr(ax, f"set_{which}lim")(lo, hi)
    a, b = getattr(ax, f"get_{which}lim")()
    e0, e1 = math.ceil(math.log10(min(a, b)) - 1e-9), math.floor(math.log10(max(a, b)) + 1e-9)
    step = every or max(1, math.ceil((e1 - e0 + 1) / 5))
    axis = getattr(ax, f"{which}axis")
    first = e0 if anchor == "bottom" else e1 - (e1 - e0) // step * step  # the labelled end: a decade
    axis.set_major_locator(FixedLocator([10.0 ** e for e in range(first, e1 + 1, step)]))
    axis.set_major_formatter(FuncFormatter(decade_label))
    axis.set_minor_locator(NullLocator())


def log_axis(ax, values, which="y", pad=1.6, marks=(1, 2, 5)):
    """A log axis spanning `values` (times / divided by `pad`), ticks at plain numbers."""
    from matplotlib.ticker import FixedLocator, FuncFormatter, NullFormatter

    v = finite_values(np.ravel(values))
    v = v[v > 0]
    lo, hi = float(v.min()) / pad, float(v.max()) * pad
    getattr(ax, f"set_{which}scale")("log")
    getattr(ax, f"set_{which}lim")(lo, hi)
    ticks = [m * 10.0 ** e for e in range(math.floor(math.log10(lo)) - 1, math.ceil(math.log10(hi)) + 1)
             for m in marks if lo <= m * 10.0 ** e <= hi]
    axis = getattr(ax, f"{which}axis")
    axis.set_major_locator(FixedLocator(ticks))
    axis.set_major_formatter(FuncFormatter(lambda x, _p: f"{x:g}"))
    axis.set_minor_formatter(NullFormatter())


def grouped_axis(ax, groups, members, width, member_labels=None, rotation=90, group_pad=None):
    """A categorical x axis of `groups` (tick labels below), each holding `members` at
    `offsets(len(members), width)`; member_labels: also name each member under its position
    (small, rotated), the group names then below them."""
    offs = offsets(len(members), width)
    if not member_labels:
        categorical_axis(ax, groups)
        return offs
    xs = [i + o for i in range(len(groups)) for o in offs]
    ax.set_xticks(xs)
    ax.set_xticklabels([member_labels[j] for _ in groups for j in range(len(members))], rotation=rotation,
                       fontsize=style.FONT["note"], ha="center" if rotation in (0, 90) else "right")
    ax.tick_params(axis="x", length=1.5, pad=1.5)
    pad = group_pad if group_pad is not None else 6 + 3.4 * max(len(m) for m in member_labels)
    for i, g in enumerate(groups):
        ax.annotate(g, (i, 0), xycoords=("data", "axes fraction"), xytext=(0, -pad), textcoords="offset points",
                    ha="center", va="top", fontsize=style.FONT["tick"], annotation_clip=False)
    return offs


def categorical_axis(ax, labels, rotation=0):
    """An x axis of categories at 0, 1, …, labelled (rotated labels end at their tick)."""
    ax.set_xticks(range(len(labels)))
    ax.set_xticklabels(labels, rotation=rotation, ha="right" if rotation else "center")


def horizon_axis(ax, ks):
    """An x axis of rollout horizons, ticked at each k."""
    ax.set_xticks(list(ks))
    ax.set_xlabel("rollout horizon $k$")


def indicator_label(K="K") -> str:
    """The one label of the hidden-velocity indicator's accuracy (every figure), K its horizon."""
    return f"indicator accuracy on $v_{{t+{K}}} > 0$"


@schemas.unguarded("an axis label, asked for by figures whose data are already checked")
def indicator_horizon(data, *sections) -> object:
    """The indicator horizon K of a data file: `config.SECTION.env.horizon` of the first section that has it."""
    for sec in sections:
        k = lookup(data, "config", sec, "env", "horizon")
        if k is not None:
            return k
    return "K"


def indicator_accuracy(r, c):
    """The indicator accuracy of row `r` in column `c`: the target-latent readout or a condition."""
    return lookup(r, "target", "accuracy") if c == "target" else lookup(r, "conditions", c, "accuracy")
