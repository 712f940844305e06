"""Every data-driven figure and table of notebooks 01–06.

Each ``fig_*`` function takes the loaded data dict of one experiment (``experiments.load``)
and returns a ``matplotlib.figure.Figure`` built without pyplot: no global state, nothing
shown, nothing saved (notebooks save through ``uwm.style.save_figure``). Each ``table_*``
function returns ``(header, rows)`` of strings for ``uwm.style.write_table``.

Rows in the data files are per seed (and per model / variant / condition); every mean ± std
here is computed from them (sample std, ddof = 1), never read from a pre-averaged field. Table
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
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from . import experiments, numbers, schemas, style
from . import stats as ustats

PAPER_DRIFT_BOUND = 2.4e-7
"""The paper's largest invariant drift over 30 steps in float32 (Fig. S1 caption)."""
EXTRAPOLATION_K = 10
"""Fig. 3B shades k ≥ 10: the paper's high-variance weak-teacher regime."""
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
INVARIANTS = {"spectrum_drift": "spectrum", "purity_drift": "purity", "entropy_drift": "entropy"}
_INVARIANT_COLORS = ("#000000", "#E69F00", "#56B4E9")
_EPS = {"complex64": float(np.finfo(np.float32).eps), "complex128": float(np.finfo(np.float64).eps)}
_LOG_FLOOR = 1e-17  # exact zeros drawn here on log axes


# --------------------------------------------------------------------------- data helpers

def _num(x) -> float:
    """A number as float; None (an absent metric) as nan. Anything else raises: a numeric string
    or a boolean in the data is a defect, not a value (uwm.schemas refuses such files)."""
    if x is None:
        return math.nan
    if isinstance(x, bool) or not isinstance(x, (int, float, np.integer, np.floating)):
        raise TypeError(f"expected a number, got {type(x).__name__} {x!r:.40}")
    return float(x)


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


def _finite(values) -> np.ndarray:
    """The values as a float array, all of them: [] when the metric is absent from every row.
    A value missing from some rows only, a non-number or a non-finite number raises instead of
    being dropped, so a mean and its "n seeds" are always over every row asked for."""
    values = list(values)
    if all(x is None for x in values):
        return np.zeros(0)
    v = np.asarray([_num(x) for x in values], float)
    if not np.isfinite(v).all():
        i = int(np.flatnonzero(~np.isfinite(v))[0])
        what = "missing" if values[i] is None else f"not finite ({values[i]})"
        raise ValueError(f"value {i + 1} of {len(values)} is {what}: refusing to drop it")
    return v


def mean_std(values) -> tuple[float, float | None]:
    """Mean and sample std (ddof = 1) of every value (see `_finite`); std None below two values."""
    v = _finite(values)
    if v.size == 0:
        return math.nan, None
    return float(v.mean()), float(v.std(ddof=1)) if v.size > 1 else None


def _pm(values, digits: int = 3) -> str:
    """"mean ± std [95 % bootstrap interval]" of the finite values (no interval below two)."""
    v = _finite(values)  # raises on a value missing from some rows only: nothing is dropped
    if not v.size:
        return MISSING
    ci = ustats.format_interval(ustats.interval(v), lambda x: numbers.fmt(x, digits))
    return numbers.fmt_pm(*mean_std(v), digits) + (f" {ci}" if ci else "")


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
    p = _num(p)
    if math.isnan(p):
        return "n/a"
    return f"{p:.2f}" if p >= 0.01 else f"{p:.1e}"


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


# ============================================================================ 01 invariants

def _dtype_rows(data, dtype):
    return [r for r in data["rows"] if r.get("dtype") == dtype]


def _steps(data, rows):
    n = max((len(_get(r, "per_step", "spectrum_drift", default=[])) for r in rows), default=0)
    steps = data.get("steps") or list(range(n))
    return np.asarray(steps[:n], float)


def _state_panel(ax, data, rows, keys, ylabel, refs=()):
    """Per-seed lines of per-step joint / reduced quantities (+ dotted reference lines)."""
    steps = _steps(data, rows)
    for key, name, col, ls in keys:
        for i, r in enumerate(rows):
            y = _get(r, "per_step", key)
            if y:
                ax.plot(steps[: len(y)], y, color=col, ls=ls, lw=0.9, alpha=0.85,
                        label=name if i == 0 else None)
    for value, name in refs:  # labelled in place: several reference lines share a style
        ax.axhline(value, color=style.COLORS["baseline"], ls=":", lw=0.8)
        ax.annotate(name, (1, value), xycoords=("axes fraction", "data"), xytext=(-2, 1.5),
                    textcoords="offset points", ha="right", va="bottom", fontsize=5,
                    color="#555555")
    ax.set_xlabel("blind step")
    ax.set_ylabel(ylabel)


def fig_s1_invariants(data: dict) -> Figure:
    """Fig. S1: per-step drift of spectrum, purity and entropy (complex64 | complex128, log
    axis, the paper's 2.4e-7 line and each dtype's machine ε), joint vs reduced purity and
    entropy, and the HS distance from the start state."""
    dtypes = _order([r.get("dtype") for r in data["rows"]], ("complex64", "complex128"))
    fig = Figure(figsize=(5.4, 3.8), layout="constrained")
    gs = fig.add_gridspec(2, 6)
    top = [fig.add_subplot(gs[0, 0:3])]
    top.append(fig.add_subplot(gs[0, 3:6], sharey=top[0]))
    bottom = [fig.add_subplot(gs[1, 2 * i: 2 * i + 2]) for i in range(3)]
    for j, (ax, dtype) in enumerate(zip(top, dtypes)):
        rows = _dtype_rows(data, dtype)
        steps = _steps(data, rows)
        for (key, name), col in zip(INVARIANTS.items(), _INVARIANT_COLORS):
            per = np.asarray([_get(r, "per_step", key, default=[]) for r in rows], float)
            if per.ndim != 2 or per.shape[1] == 0:
                continue
            worst = np.clip(per.max(0), _LOG_FLOOR, None)  # max over seeds, per step
            ax.plot(steps[1:], worst[1:], color=col, lw=1.0, label=f"{name} (max over seeds)")
        ax.axhline(PAPER_DRIFT_BOUND, color=style.COLORS["lstm"], ls="--", lw=0.8,
                   label="paper's bound 2.4e-7")
        if dtype in _EPS:
            ax.axhline(_EPS[dtype], color=style.COLORS["baseline"], ls=":", lw=0.8, label="machine ε")
        ax.set_yscale("log")
        ax.set_xlabel("blind step")
        _panel(ax, "AB"[j], dtype)
        if j == 0:
            ax.set_ylabel("|invariant(k) − invariant(0)|")
        else:
            ax.tick_params(labelleft=False)
    top[0].legend(loc="lower right", ncols=1, handlelength=1.8)
    ref = _order(dtypes, ("complex128", "complex64"))[0] if dtypes else None
    rows = _dtype_rows(data, ref)
    uwm = _get(data, "config", "train", "uwm", default={}) or {}
    d_sys, d_env = uwm.get("d_sys"), uwm.get("d_env")
    joint, red = style.COLORS["uwm"], style.COLORS["lstm_residual"]
    refs = [(1 / (d_sys * d_env), f"1/{d_sys * d_env}"), (1 / d_sys, f"1/{d_sys}")] if d_sys and d_env else []
    _state_panel(bottom[0], data, rows, [("purity", "joint ρ", joint, "-"),
                                         ("reduced_purity", "reduced ρ_S", red, "--")], "purity", refs)
    refs = [(math.log(d_sys * d_env), f"log {d_sys * d_env}"), (math.log(d_sys), f"log {d_sys}")] if d_sys and d_env else []
    _state_panel(bottom[1], data, rows, [("entropy", "joint ρ", joint, "-"),
                                         ("reduced_entropy", "reduced ρ_S", red, "--")],
                 "von Neumann entropy", refs)
    _state_panel(bottom[2], data, rows, [("hs_from_start", "joint ρ", joint, "-"),
                                         ("reduced_hs_from_start", "reduced ρ_S", red, "--")],
                 "HS distance from step 0")
    for ax, letter, title in zip(bottom, "CDE", ("purity", "entropy", "distance")):
        _panel(ax, letter, title)
        ax.set_title(ref, loc="right", fontsize=5.5, color="#555555")
    bottom[2].legend(loc="lower right", fontsize=5)  # one legend for C–E (same line styles)
    return fig


def table_s1_invariants(data: dict):
    """Max drift of each invariant over seeds, states and 30 steps, per dtype."""
    header = ["dtype", "seeds", "max spectrum drift", "max purity drift", "max entropy drift",
              "max trace error", "min eigenvalue", f"spectrum drift < {PAPER_DRIFT_BOUND:.1e}"]
    rows = []
    for dtype in _order([r.get("dtype") for r in data["rows"]], ("complex64", "complex128")):
        rs = _dtype_rows(data, dtype)
        mx = {k: max(_finite([r.get(k) for r in rs]), default=math.nan)
              for k in ("max_spectrum_drift", "max_purity_drift", "max_entropy_drift")}
        trace = max((max(_finite(_get(r, "per_step", "trace_error", default=[])), default=math.nan)
                     for r in rs), default=math.nan)
        mins = _finite([min(v) if (v := _get(r, "per_step", "min_eigenvalue")) else None for r in rs])
        below = MISSING if math.isnan(mx["max_spectrum_drift"]) else (
            "yes" if mx["max_spectrum_drift"] < PAPER_DRIFT_BOUND else "no")
        rows.append([dtype, str(len({r.get("seed") for r in rs})), _sci(mx["max_spectrum_drift"]),
                     _sci(mx["max_purity_drift"]), _sci(mx["max_entropy_drift"]), _sci(trace),
                     _sci(mins.min() if mins.size else math.nan), below])
    return header, rows


# ============================================================================ 02 collapse

def collapse_thresholds(data: dict) -> tuple[float, float]:
    """(R² threshold, rank threshold) parsed from data["rule"] (0.05, 2 if absent)."""
    rule = str(data.get("rule", ""))
    r2 = re.search(r"R²\s*<\s*([\d.]+)", rule)
    rank = re.search(r"rank\s*<\s*([\d.]+)", rule)
    return float(r2.group(1)) if r2 else 0.05, float(rank.group(1)) if rank else 2.0


def _collapsed(row, r2_min, rank_min) -> bool:
    if "collapsed" in row:
        return bool(row["collapsed"])
    return _num(row.get("probe_r2")) < r2_min or _num(row.get("effective_rank")) < rank_min


def fig_s2_collapse(data: dict) -> Figure:
    """Fig. S2: covariance effective rank vs held-out probe R², one small point per seed,
    a large marker per model mean, the failure region (R² < 0.05 or rank < 2) shaded."""
    r2_min, rank_min = collapse_thresholds(data)
    rows = data["rows"]
    fig, (ax,) = _figure(style.COLUMN_WIDTH, 2.6)
    ranks = _finite([r.get("effective_rank") for r in rows])
    r2s = _finite([r.get("probe_r2") for r in rows])
    # A fully collapsed run has effective rank 0, which a log axis cannot show: the axis starts
    # below the smallest positive rank and such runs sit on its left edge (and say so).
    pos = ranks[ranks > 0]
    x_lo = min(1.0, pos.min() * 0.8) if pos.size else 1.0
    n_zero = int((ranks <= 0).sum())
    x_hi = max(2 * rank_min, ranks.max() * 1.4) if ranks.size else 100.0
    y_lo = min(-0.05, r2s.min() - 0.05) if r2s.size else -0.05
    y_hi = max(1.02, r2s.max() + 0.05) if r2s.size else 1.02
    # Log scale and limits before anything is drawn: a linear autoscale first would put the
    # left limit at or below 0, which matplotlib then warns about when switching to log.
    _log_axis(ax, "x", x_lo, x_hi)
    shade = dict(color=style.COLORS["baseline"], alpha=0.2, lw=0)
    # the failure region {R² < r2_min} ∪ {rank < rank_min}: one L-shaped patch
    ax.fill([x_lo, x_hi, x_hi, rank_min, rank_min, x_lo],
            [y_lo, y_lo, r2_min, r2_min, y_hi, y_hi], zorder=0, **shade)
    groups = _groups(rows, "model")
    for m in _order(groups):
        rs, col = groups[m], color(m)
        x = np.clip(_finite([r.get("effective_rank") for r in rs]), x_lo, None)
        y = _finite([r.get("probe_r2") for r in rs])
        k = sum(_collapsed(r, r2_min, rank_min) for r in rs)
        ax.scatter(x, y, s=9, color=col, alpha=0.6, linewidths=0, zorder=2)
        ax.scatter([x.mean()], [y.mean()], s=45, color=col, edgecolors="black", linewidths=0.6,
                   zorder=3, label=f"{label(m)} ({k}/{len(rs)} collapsed)")
    ax.set_ylim(y_lo, y_hi)
    ax.set_xlabel("covariance effective rank (held-out latents)"
                  + (f"; {n_zero} run(s) of rank 0 on the left edge" if n_zero else ""))
    ax.set_ylabel("held-out probe R² (v_t)")
    handles, labels = ax.get_legend_handles_labels()
    handles.append(Patch(**shade))
    labels.append(f"failure: R² < {r2_min:g} or rank < {rank_min:g}")
    fig.legend(handles, labels, loc="outside lower center", ncols=2, fontsize=5.5)
    return fig


def table_collapse(data: dict):
    """Per model: probe R², effective rank, pairwise distance, collapsed seeds, parameters."""
    r2_min, rank_min = collapse_thresholds(data)
    header = ["model", "probe R²", "effective rank", "pairwise distance", "latent dim",
              "collapsed seeds", "parameters"]
    groups = _groups(data["rows"], "model")
    rows = []
    for m in _order(groups):
        rs = groups[m]
        k = sum(_collapsed(r, r2_min, rank_min) for r in rs)
        rows.append([label(m), _pm([r.get("probe_r2") for r in rs]),
                     _pm([r.get("effective_rank") for r in rs], 2),
                     _pm([r.get("pairwise_distance") for r in rs]),
                     _count_cell([r.get("latent_dim") for r in rs]), f"{k}/{len(rs)}",
                     _count_cell([_params(r.get("parameters")) for r in rs])])
    return header, rows


@paper_vs_all()
def table_s1_anticollapse(data: dict):
    """Per regulariser of the UWM sweep: probe R² mean ± std, min over seeds, collapsed seeds."""
    r2_min, rank_min = collapse_thresholds(data)
    header = ["regulariser", "probe R²", "min probe R²", "effective rank", "collapsed seeds"]
    sweep = data.get("sweep") or []
    groups = _groups(sweep, "regulariser")
    order = _order(groups, tuple(_get(data, "config", "regularisers", default=()) or ()))
    rows = []
    for g in order:
        rs = groups[g]
        r2 = _finite([r.get("probe_r2") for r in rs])
        k = sum(_collapsed(r, r2_min, rank_min) for r in rs)
        rows.append([str(g), _pm(r2), f"{r2.min():.3f}" if r2.size else MISSING,
                     _pm([r.get("effective_rank") for r in rs], 2), f"{k}/{len(rs)}"])
    return header, rows


def table_lstm_protocols(data: dict):
    """The LSTM-JEPA collapse investigation: each protocol tried (first seed), beside the
    default run of the same seed."""
    r2_min, rank_min = collapse_thresholds(data)
    header = ["protocol", "overrides", "seed", "probe R²", "effective rank", "final loss", "collapsed"]
    seed0 = (data.get("seeds") or [None])[0]
    base = [r for r in data["rows"] if r.get("model") == "lstm" and r.get("seed") == seed0]
    rows = [["default (ema_only)", "—", str(r["seed"]), f"{r['probe_r2']:.3f}",
             f"{r['effective_rank']:.2f}", f"{r['final_loss']:.3g}",
             "yes" if _collapsed(r, r2_min, rank_min) else "no"] for r in base]
    for r in data.get("lstm_protocols") or []:
        over = ", ".join(f"{k}={v}" for k, v in (r.get("overrides") or {}).items())
        rows.append([r["protocol"], over, str(r["seed"]), f"{r['probe_r2']:.3f}",
                     f"{r['effective_rank']:.2f}", f"{r['final_loss']:.3g}",
                     "yes" if _collapsed(r, r2_min, rank_min) else "no"])
    return header, rows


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


# ============================================================================ 04 blind rollout

BLIND_ORDER = ("uwm", "lstm_mlp", "lstm_residual")


def _blind_color(m) -> str:
    return style.COLORS["lstm"] if m == "lstm_mlp" else color(m)


def _per_seed(rows, key, ks):
    return [[_get(r, key, k) for k in ks] for r in rows]


def _horizons(data, key, metric):
    ks = data.get(key)
    if not ks:
        ks = sorted({int(k) for r in data["rows"] for k in (r.get(metric) or {})})
    return [int(k) for k in ks]


def trained_horizon(data: dict):
    return _get(data, "config", "train", "horizon")


def fig3_blind_rollout(data: dict) -> Figure:
    """Fig. 3: A, top-1 retrieval vs k per model with each model's no-predictor baseline
    (dashed) and chance 1/n_candidates; B, ΔR² = teacher − blind vs k, the trained horizon
    dashed and k ≥ 10 shaded."""
    groups = _groups(data["rows"], "model")
    models = _order(groups, BLIND_ORDER)
    fig, (a, b) = _figure(style.TEXT_WIDTH, 2.4, 1, 2)
    rk = _horizons(data, "retrieval_horizons", "retrieval")
    offs = _offsets(len(models), 0.5)
    for m, off in zip(models, offs):
        col = _blind_color(m)
        _line_band(a, rk, _per_seed(groups[m], "retrieval", rk), col, label(m), offset=off)
        _line_band(a, rk, _per_seed(groups[m], "retrieval_no_predictor", rk), col, ls="--",
                   marker="s", offset=off, points=False)
    n = _get(data, "config", "n_candidates")
    chance = _get(data, "config", "chance", default=(1 / n if n else None))
    if chance is not None:
        a.axhline(chance, color=style.COLORS["baseline"], ls=":", lw=0.9)
    _horizon_axis(a, rk)
    a.set_ylabel("top-1 retrieval accuracy")
    _panel(a, "A", "future-latent retrieval")
    handles, labels = a.get_legend_handles_labels()
    handles += [Line2D([], [], color="black", ls="--", marker="s", ms=3),
                Line2D([], [], color=style.COLORS["baseline"], ls=":")]
    labels += ["no predictor (context latent)", f"chance 1/{n}" if n else "chance"]
    a.legend(handles, labels, loc="upper center", bbox_to_anchor=(0.5, -0.18), ncols=2)

    hk = _horizons(data, "horizons", "delta_r2")
    drawn = [_line_band(b, hk, _per_seed(groups[m], "delta_r2", hk), _blind_color(m), label(m), offset=off)
             for m, off in zip(models, offs)]
    b.axhline(0, color="black", lw=0.5)
    k_train = trained_horizon(data)
    if k_train is not None:
        b.axvline(k_train, color="black", ls="--", lw=0.8, label=f"trained horizon k = {k_train}")
    if hk and max(hk) >= EXTRAPOLATION_K:
        b.axvspan(EXTRAPOLATION_K - 0.5, max(hk) + 1, color=style.COLORS["baseline"], alpha=0.15,
                  lw=0, label=f"k ≥ {EXTRAPOLATION_K}: weak-teacher regime")
        b.set_xlim(min(hk) - 1, max(hk) + 1)
    _horizon_axis(b, hk)
    clipped = _clip_linear(b, np.concatenate([d.ravel() for d in drawn]) if drawn else [], hi_min=1.0)
    b.set_ylabel("ΔR² = R²(teacher) − R²(blind)" + (f"\n(▲▼: {clipped} seed values beyond the axis)" if clipped else ""))
    _panel(b, "B", "ΔR² under blind rollout (lower is better)")
    b.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0))
    return fig


@paper_vs_all()
def table3_delta_r2(data: dict):
    """ΔR² mean ± std per model (rows) and horizon k (columns)."""
    groups = _groups(data["rows"], "model")
    ks = _horizons(data, "horizons", "delta_r2")
    header = ["model"] + [f"k = {k}" for k in ks]
    rows = [[label(m)] + [_pm([_get(r, "delta_r2", k) for r in groups[m]]) for k in ks]
            for m in _order(groups, BLIND_ORDER)]
    return header, rows


def table_blind_r2(data: dict):
    """Teacher R², blind R², ΔR², retrieval (with the no-predictor baseline) and the mean
    blind↔target latent distance, per model and k."""
    groups = _groups(data["rows"], "model")
    ks = _horizons(data, "horizons", "delta_r2")
    header = ["model", "k", "teacher R²", "blind R²", "ΔR²", "top-1 retrieval",
              "no-predictor retrieval", "blind↔target distance"]
    rows = []
    for m in _order(groups, BLIND_ORDER):
        rs = groups[m]
        for k in ks:
            rows.append([label(m), str(k)] + [_pm([_get(r, key, k) for r in rs]) for key in
                        ("teacher_r2", "blind_r2", "delta_r2", "retrieval", "retrieval_no_predictor",
                         "blind_target_distance")])
    return header, rows


def spectrum_share(row: dict, k):
    """Theorem S1's share of ‖ρ̂ − σ‖² at horizon k that no unitary can remove (None if absent)."""
    gap, hs = _get(row, "spectrum_gap", k), _get(row, "hs_sq", k)
    return gap / hs if gap is not None and hs else None


def table_blind_diagnostics(data: dict):
    """Why the blind R² is low, per model and k: the target-fitted blind R²; a probe fitted on
    the blind latents themselves; for UWM-JEPA the orbit-projected probe (teacher and blind) and
    the share of the squared HS distance to the target that no unitary can remove (Theorem S1)."""
    groups = _groups(data["rows"], "model")
    ks = _horizons(data, "horizons", "delta_r2")
    header = ["model", "k", "blind R²", "blind-fitted R²", "orbit teacher R²", "orbit blind R²",
              "spectrum share of ‖ρ̂ − σ‖²"]
    rows = []
    for m in _order(groups, BLIND_ORDER):
        rs = groups[m]
        for k in ks:
            rows.append([label(m), str(k)] + [_pm([_get(r, key, k) for r in rs]) for key in
                        ("blind_r2", "blind_fit_r2", "orbit_teacher_r2", "orbit_blind_r2")]
                        + [_pm([spectrum_share(r, k) for r in rs])])
    return header, rows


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


def _indicator_acc(r, c):
    return _get(r, "target", "accuracy") if c == "target" else _get(r, "conditions", c, "accuracy")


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



# ============================================================================ 02 LSTM tuning (Optuna)

def _trial_label(t: dict) -> str:
    r = t["recipe"]
    reg = {"ema_only": "none", "ema_vicreg": "VICReg", "ema_barlow": "Barlow"}.get(r["regulariser"], r["regulariser"])
    if r["regulariser"] != "ema_only":
        reg += f" on {r['reg_on']} ×{numbers.fmt(r['reg_weight'], 2)}"
    return reg


def fig_lstm_tuning(data: dict) -> Figure:
    """The vector-protocol search: A, every trial's objective in trial order with the running
    best (trial 0 is the authors' recipe); B, the fANOVA importance of each searched parameter."""
    fig, (a, b) = _figure(6.6, 2.4, 1, 2, width_ratios=[1.5, 1])
    trials = sorted(data["trials"], key=lambda t: t["number"])
    n = [t["number"] for t in trials]
    v = np.array([t["value"] for t in trials], float)
    a.scatter(n, v, s=10, color=color("lstm"), zorder=3, label="trial")
    a.step(n, np.maximum.accumulate(v), where="post", color="black", lw=0.8, label="best so far")
    a.scatter([n[0]], [v[0]], s=30, facecolors="none", edgecolors="#B2182B", lw=0.9, zorder=4,
              label="authors' recipe (trial 0)")
    best = data["chosen"]["trial"]
    a.annotate(f"chosen: trial {best}", (best, data["chosen"]["objective"]), xytext=(4, -10),
               textcoords="offset points", fontsize=6)
    a.set_xlabel("trial")
    a.set_ylabel("objective: probe R² (collapsed = 0)")
    a.set_ylim(min(-0.05, float(v.min()) - 0.05), 1.02)
    a.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize=5.5)
    _panel(a, "A", f"optimisation history, validation seeds {', '.join(map(str, data['validation_seeds']))}")
    imp = data.get("importances") or {}
    if "unavailable" in imp or not imp:
        b.text(0.5, 0.5, "importances unavailable\n(too few trials)", ha="center", va="center",
               transform=b.transAxes, fontsize=6)
        b.set_axis_off()
    else:
        names = sorted(imp, key=imp.get)
        b.barh(range(len(names)), [imp[k] for k in names], color=color("lstm"), alpha=0.6)
        b.set_yticks(range(len(names)))
        b.set_yticklabels(names, fontsize=5.5)
        b.set_xlabel("fANOVA importance")
    _panel(b, "B", "what the objective depends on")
    return fig


def table_lstm_tuning(data: dict):
    """Every trial of the search: its recipe, objective and collapsed validation seeds."""
    header = ["trial", "lr", "warm-up", "τ", "τ schedule", "loss", "anti-collapse", "LayerNorm",
              "act.", "weight decay", "clip", "objective", "collapsed seeds"]
    rows = []
    for t in sorted(data["trials"], key=lambda t: -t["value"]):
        r = t["recipe"]
        chosen = " (chosen)" if t["number"] == data["chosen"]["trial"] else ""
        authors = " (authors')" if t["number"] == 0 else ""
        rows.append([f"{t['number']}{chosen}{authors}", _sci(r["lr"], 2), str(r["warmup"]), str(r["tau"]),
                     r["tau_schedule"], "L2-normalised" if r["loss_norm"] == "l2" else "raw", _trial_label(t),
                     "yes" if r["head_norm"] == "layernorm" else "no", r["head_act"].upper(),
                     _sci(r["weight_decay"], 0) if r["weight_decay"] else "0",
                     str(r["grad_clip"]) if r["grad_clip"] else "none", numbers.fmt(t["value"]),
                     f"{sum(bool(q['collapsed']) for q in t['per_seed'])} of {len(t['per_seed'])}"])
    return header, rows


# ============================================================================ 07 multiverse

def table_protocol_validation(data: dict):
    """The filter-tying validation: per reading, the probe R² and rank on each validation seed."""
    seeds = data["validation_seeds"]
    header = ["filter tying"] + [f"R² (seed {s})" for s in seeds] + ["mean (collapsed = 0)", "effective rank", "default"]
    rows = []
    for tying, score in data["scores"].items():
        rs = {r["seed"]: r for r in data["rows"] if r["filter_tying"] == tying}
        rows.append([tying] + [numbers.fmt(rs[s]["probe_r2"]) for s in seeds] + [
            numbers.fmt(score), _pm([rs[s]["effective_rank"] for s in seeds], 2),
            "yes" if tying == data["chosen"]["filter_tying"] else ""])
    return header, rows


AXIS_LABELS = {"obs_phase": "phase", "filter_tying": "tying", "probe": "probe", "readout": "readout",
               "vector_protocol": "vector", "teacher_fed": "TF fed"}


def multiverse_claims(claims: list[dict]) -> list[dict]:
    """The claims the multiverse maps and that have a statistic in every universe."""
    return [c for c in claims if c.get("holds_in") and all("mean" in u for u in c["holds_in"]["universes"])]


VERDICT_COLORS = {"reproduced": "#1B7837", "partly": "#E08214", "not reproduced": "#B2182B"}


def fig_multiverse(claims: list[dict], paper: dict | None = None) -> Figure:
    """Specification curves: for each mapped claim, its statistic in every universe (mean and
    the per-seed points), universes sorted by the mean, the default universe ringed, the paper's
    value as a dashed line, the point's colour the universe's verdict; below each curve an
    indicator panel marks the choices in which the universe departs from the default."""
    cs = multiverse_claims(claims)
    ncol = 2
    nrow = max(1, math.ceil(len(cs) / ncol))
    fig = Figure(figsize=(6.8, 2.0 * nrow), layout="constrained")
    outer = fig.add_gridspec(nrow, ncol)
    axes_names = list(AXIS_LABELS)
    for i, c in enumerate(cs):
        inner = outer[i // ncol, i % ncol].subgridspec(2, 1, height_ratios=[2.2, 1], hspace=0.05)
        top, bottom = fig.add_subplot(inner[0]), fig.add_subplot(inner[1])
        us = sorted(c["holds_in"]["universes"], key=lambda u: (u["mean"], u["label"]))
        default = next(u["choices"] for u in us if u["label"] == "default")
        for x, u in enumerate(us):
            col = VERDICT_COLORS.get(u["verdict"], "#777777")
            top.scatter(np.full(len(u["values"]), x), u["values"], s=4, color=col, alpha=0.45, linewidths=0)
            top.scatter([x], [u["mean"]], s=16, color=col, zorder=3)
            if u["label"] == "default":
                top.scatter([x], [u["mean"]], s=60, facecolors="none", edgecolors="black", lw=0.8, zorder=4)
            for j, ax_name in enumerate(axes_names):
                if u["choices"].get(ax_name) != default.get(ax_name):
                    bottom.scatter([x], [j], s=9, marker="s", color="#333333")
        ref = (c.get("interval") or {}).get("paper")
        if ref is not None:
            top.axhline(ref, color="#555555", ls="--", lw=0.7)
        top.set_xticks([])
        top.set_xlim(-0.6, len(us) - 0.4)
        top.set_ylabel(_short(c["holds_in"]["universes"][0].get("statistic", "")), fontsize=5.5)
        _panel(top, chr(ord("A") + i), f"{c['id']}: reproduced in {c['holds_in']['reproduced']} of {c['holds_in']['tried']}")
        bottom.set_yticks(range(len(axes_names)))
        bottom.set_yticklabels([AXIS_LABELS[a] for a in axes_names], fontsize=5)
        bottom.set_ylim(-0.6, len(axes_names) - 0.4)
        bottom.set_xlim(-0.6, len(us) - 0.4)
        bottom.set_xticks(range(len(us)))
        bottom.set_xticklabels([])
        bottom.grid(axis="y", lw=0.3, color="#DDDDDD")
    handles = [Line2D([], [], ls="", marker="o", color=v, ms=4) for v in VERDICT_COLORS.values()]
    handles += [Line2D([], [], ls="", marker="o", mfc="none", mec="black", ms=6), Line2D([], [], ls="--", color="#555555")]
    fig.legend(handles, list(VERDICT_COLORS) + ["default universe", "paper's value"], loc="outside lower center",
               ncol=5, fontsize=6)
    return fig


def _short(text: str, n: int = 28) -> str:
    return text if len(text) <= n else text[: n - 1] + "…"


def table_multiverse(claims: list[dict]):
    """Every mapped claim in every universe: the verdict, the statistic's mean and its per-seed values."""
    header = ["claim", "universe", "verdict", "statistic", "mean", "per seed"]
    rows = []
    for c in claims:
        h = c.get("holds_in")
        if not h:
            continue
        for u in h["universes"]:
            rows.append([c["id"], u["label"], u["verdict"], u.get("statistic", "—"),
                         numbers.fmt(u["mean"]) if "mean" in u else MISSING,
                         ", ".join(numbers.fmt(v) for v in u.get("values", [])) or MISSING])
    return header, rows


# Every public fig_*/table_* builder refuses NaN, infinities, wrong-typed values and keys missing on
# one seed (uwm.schemas.value_problem) instead of drawing or averaging around them.
schemas.guard_module(globals())
