"""One figure style for every notebook, byte-stable figure files, Markdown + LaTeX tables.

Never selects a backend: notebooks use the inline one, unit tests set Agg in conftest.
"""

from __future__ import annotations

import io
import os
import re
from pathlib import Path
from typing import NamedTuple

from .provenance import atomic_write_bytes, atomic_write_text

# =========================================================================== where a figure sits
# The paper's page (uwm-jepa.tex): a4paper, twocolumn, left = right = 1.8 cm, top = bottom = 2 cm,
# columnsep = 0.6 cm. A figure is drawn at the width of the slot it fills, so that its points are
# the printed points: a column-wide figure at COLUMN_WIDTH, a full-width one at TEXT_WIDTH.
_CM = 1 / 2.54
TEXT_WIDTH = (21.0 - 2 * 1.8) * _CM            # 6.85 in: \textwidth (and \linewidth of the one-column supplement)
COLUMN_WIDTH = (TEXT_WIDTH - 0.6 * _CM) / 2     # 3.31 in: \columnwidth
TEXT_HEIGHT = (29.7 - 2 * 2.0) * _CM           # 10.1 in: \textheight
SUBFIGURE_WIDTH = 0.48 * TEXT_WIDTH             # Fig. 1a and 1b: two 0.48\textwidth subfigures
S1_WIDTH = 0.72 * TEXT_WIDTH                    # Fig. S1: \includegraphics[width=0.72\textwidth]
MAX_HEIGHT = 0.85 * TEXT_HEIGHT                 # a figure and its caption on one page

SAVE_PAD = 0.02
"""Inches of white `save_figure` keeps around a figure's tight box (the printed width is the box plus twice this)."""


def inset(fig, left=0.0, bottom=0.0, width=1.0, height=1.0) -> list:
    """An axes rectangle (figure fractions) inside the save pad: a drawing that fills its canvas
    prints at the figure's own width, its points the printed points."""
    w, h = fig.get_size_inches()
    px, py = SAVE_PAD / w, SAVE_PAD / h
    return [px + left * (1 - 2 * px), py + bottom * (1 - 2 * py), width * (1 - 2 * px), height * (1 - 2 * py)]


MIN_FONT_SIZE = 6.0
"""No text of any figure is smaller than this at print size (tests/test_figure_style.py)."""
FONT = {"note": 6.0, "tick": 6.5, "legend": 6.5, "label": 7.0, "title": 7.5}
"""The few font sizes a figure uses (points at print size); "note" is the smallest allowed."""


# =========================================================================== the models
class ModelStyle(NamedTuple):
    color: str
    marker: str
    what: str


MODEL_STYLES = {
    "uwm": ModelStyle("#0072B2", "o", "UWM-JEPA (density-matrix latent, unitary predictor)"),
    "uwm_orbit": ModelStyle("#332288", "*", "UWM-JEPA trained on the orbit-projected target (Corollary S2)"),
    "lstm": ModelStyle("#D55E00", "s", "LSTM-JEPA, plain MLP predictor (every LSTM-JEPA and LSTM-CF size)"),
    "lstm_residual": ModelStyle("#E69F00", "^", "LSTM-JEPA, residual MLP predictor"),
    "lstm_matched": ModelStyle("#8C510A", "p", "LSTM-JEPA parameter-matched to UWM-JEPA (MLP width 12)"),
    "gru": ModelStyle("#009E73", "v", "GRU encoder"),
    "ortho": ModelStyle("#CC79A7", "<", "orthogonal RNN encoder"),
    "mlp": ModelStyle("#56B4E9", ">", "MLP encoder"),
    "supervised": ModelStyle("#882255", "H", "directly supervised recurrent control"),
    "lie": ModelStyle("#999933", "P", "matched LSTM-JEPA encoder, Lie-algebra predictor"),
    "transformer": ModelStyle("#CC6677", "X", "matched LSTM-JEPA encoder, Transformer predictor"),
    "ssm": ModelStyle("#44AA99", "h", "matched LSTM-JEPA encoder, diagonal state-space predictor"),
    "ode": ModelStyle("#AA4499", "8", "matched LSTM-JEPA encoder, neural-ODE predictor"),
}
"""The style table: one colour and one marker per model the package trains, in every figure
(colour-blind-safe Okabe-Ito hues first, then Tol's). The order is the legend order everywhere.
A model's fill says how it was trained: teacher-forced targets open (white face), counterfactual
targets, and every model without a protocol, filled (`model_style`)."""
MODEL_ORDER = tuple(MODEL_STYLES)
COLORS = {k: s.color for k, s in MODEL_STYLES.items()}
"""Model key -> colour (the table's colours)."""

_SPECIAL = {"lstm_cf_matched": "lstm_matched", "lstm_mlp": "lstm"}


def model_base(key) -> str | None:
    """The style-table entry a model key is drawn as: uwm_cf, uwm_teacher, uwm_cf_lr1e-3 -> uwm;
    lstm_cf_h63 -> lstm; lstm_cf_matched -> lstm_matched; None for a key that is no model."""
    key = str(key)
    if key in MODEL_STYLES:
        return key
    if key in _SPECIAL:
        return _SPECIAL[key]
    if key.startswith("lstm") and key.endswith("_matched"):
        return "lstm_matched"
    for base in sorted(MODEL_STYLES, key=len, reverse=True):
        if key.startswith(base + "_"):
            return base
    return None


def is_teacher(key) -> bool:
    """Trained on teacher-forced targets (drawn open)."""
    return "teacher" in str(key)


def model_style(key) -> dict:
    """{base, color, marker, filled, face}: how model `key` is drawn (face: the marker's fill)."""
    base = model_base(key)
    s = MODEL_STYLES[base] if base else ModelStyle(GREYS["mid"], "o", "not a model")
    filled = not is_teacher(key)
    return {"base": base, "color": s.color, "marker": s.marker, "filled": filled,
            "face": s.color if filled else "white"}


def gid(key) -> str | None:
    """The artist id that marks an artist as model `key`'s (None for a key that is no model)."""
    return f"model:{key}" if model_base(key) else None


def tag(artists, key):
    """Mark `artists` (an artist, a container such as errorbar's, or a list) as model `key`'s."""
    g = gid(key)
    stack = [artists]
    while stack:
        a = stack.pop()
        if a is None:
            continue
        if isinstance(a, (list, tuple)):
            stack.extend(a)
        elif hasattr(a, "set_gid"):
            a.set_gid(g)
            if hasattr(a, "get_children") and type(a).__name__.endswith("Container"):
                stack.extend(a.get_children())
    return artists


# =========================================================================== everything else
GREYS = {"ink": "#000000", "dark": "#404040", "mid": "#808080", "light": "#B3B3B3", "band": "#E6E6E6"}
"""The non-model palette: references, bands, conditions, annotations. No model is grey."""
REFERENCE = {
    "zero": dict(color=GREYS["light"], lw=0.6, ls="-"),
    "majority": dict(color=GREYS["dark"], lw=0.8, ls="--"),
    "chance": dict(color=GREYS["dark"], lw=0.8, ls=":"),
    "nominal": dict(color=GREYS["dark"], lw=0.8, ls="--"),
    "horizon": dict(color=GREYS["dark"], lw=0.8, ls="-."),
    "bound": dict(color=GREYS["mid"], lw=0.8, ls=":"),
    "level": dict(color=GREYS["mid"], lw=0.7, ls=(0, (1, 1.5))),
}
"""One line style per kind of reference line (axhline / axvline keyword arguments)."""
CONDITION_LINES = ("-", "--", "-.", (0, (1, 1.2)), (0, (5, 1.5, 1, 1.5, 1, 1.5)))
"""Line styles that tell conditions of one model apart (k, an invariant, a protocol variant)."""
BAND = dict(color=GREYS["band"], lw=0, zorder=0)
"""A shaded region (failure region, extrapolation regime)."""

PAPER_MARKER = "D"
PAPER = dict(marker=PAPER_MARKER, ms=4.0, mfc=GREYS["mid"], mec="white", mew=0.5, color=GREYS["mid"],
             ls="none", elinewidth=0.8, capsize=0, zorder=6)
"""The paper's value, the same in every figure: a grey diamond, its sd as a grey bar (errorbar kw)."""
PAPER_LABEL = "paper mean ± sd"
MEAN_LABEL = "mean, 95 % bootstrap CI (BCa)"
"""Our error bars on bounded quantities: the 95 % bootstrap interval of the mean over seeds
(`uwm.stats.interval`: BCa from three distinct values, percentile with two)."""
MEDIAN_LABEL = "median, interquartile range"
"""Our error bars on unbounded quantities (ΔR², the R² of a blind rollout): see `UNBOUNDED_RULE`."""
SEED_LABEL = "one seed"
UNBOUNDED_RULE = ("ΔR² and the R² of blind rollouts have no bound (a blind R² can lie decades below −1): "
                  "their panels show the median over seeds with its interquartile range and every seed, on a "
                  "symmetric-log axis that is linear within ±1 and logarithmic beyond; no value is clipped.")
"""The one rule for unbounded ΔR² / R², said in each caption of a figure that has such a panel."""
CAPTION_MEAN = ("Small markers are single seeds; a large marker is the mean over {seeds}, its bar the 95 % "
                "bootstrap interval of that mean (BCa from three distinct values, percentile with two).")
CAPTION_MEDIAN = UNBOUNDED_RULE
CAPTION_PAPER = "Grey diamonds: the paper's mean ± sd where it gives a number (data/paper_reported.json)."
CAPTION_MODELS = ("Colour and marker name the model, the same in every figure; open markers: trained on "
                  "teacher-forced targets, filled: counterfactual targets.")
"""The sentences every figure caption shares (`uwm.experiments.<name>.prose.CAPTIONS`)."""

RC = {
    "font.family": "DejaVu Sans",  # bundled with matplotlib: no findfont fallbacks
    "font.size": FONT["label"],
    "axes.titlesize": FONT["title"],
    "axes.labelsize": FONT["label"],
    "xtick.labelsize": FONT["tick"],
    "ytick.labelsize": FONT["tick"],
    "legend.fontsize": FONT["legend"],
    "legend.title_fontsize": FONT["legend"],
    "legend.frameon": False,
    "legend.handlelength": 1.6,
    "legend.columnspacing": 1.2,
    "figure.titlesize": FONT["title"],
    "figure.figsize": (COLUMN_WIDTH, 2.4),
    "figure.dpi": 150,
    "axes.linewidth": 0.6,
    "axes.spines.top": False,
    "axes.spines.right": False,
    "axes.titlepad": 4.0,
    "axes.labelpad": 2.5,
    "lines.linewidth": 1.0,
    "lines.markersize": 3,
    "xtick.major.width": 0.6,
    "ytick.major.width": 0.6,
    "xtick.major.size": 2.5,
    "ytick.major.size": 2.5,
    "xtick.minor.size": 1.5,
    "ytick.minor.size": 1.5,
    "grid.linewidth": 0.4,
    "mathtext.fontset": "dejavusans",
    "pdf.fonttype": 42,  # embed TrueType: text stays editable/searchable
    "svg.hashsalt": "uwm",  # fixed SVG ids
    "savefig.dpi": 200,
}

# Metadata that would otherwise change on every save (dates, software strings).
_METADATA = {"pdf": {"CreationDate": None}, "png": {"Software": None}, "svg": {"Date": None}}


def apply() -> None:
    """Set the shared rcParams (call once at the top of every notebook). The default colour
    cycle is greys: a line drawn without a colour never takes a model's."""
    import matplotlib as mpl
    from cycler import cycler

    mpl.rcParams.update(RC)
    mpl.rcParams["axes.prop_cycle"] = cycler(color=[GREYS["ink"], GREYS["mid"], GREYS["dark"], GREYS["light"]])


# =========================================================================== mathtext
_MATH = [
    (re.compile(r"ΔR²"), lambda m: r"$\Delta R^2$"),
    (re.compile(r"R²_(\w+)"), lambda m: r"$R^2_{\mathrm{" + m.group(1) + "}}$"),
    (re.compile(r"R²"), lambda m: r"$R^2$"),
    (re.compile(r"‖\[H0,\s?H1\]‖/\((2\s?)?‖H0‖\s?‖H1‖\)"),  # ours, or the authors' (with the 2)
     lambda m: r"$\|[H_0,H_1]\|/(" + ("2" if m.group(1) else "") + r"\|H_0\|\,\|H_1\|)$"),
    (re.compile(r"‖H1‖\s?/\s?‖H0‖"), lambda m: r"$\|H_1\|/\|H_0\|$"),
    (re.compile(r"ρ_S"), lambda m: r"$\rho_S$"),
    (re.compile(r"\bv_t\b"), lambda m: r"$v_t$"),
    (re.compile(r"\bk\s?=\s?(\d+)"), lambda m: f"$k={m.group(1)}$"),
    (re.compile(r"\bH([01])\b"), lambda m: f"$H_{m.group(1)}$"),
]


def math(text: str) -> str:
    """A label built from data (a claim's statistic, a table header) with its symbols in mathtext:
    ΔR², R²_teacher, ‖H1‖/‖H0‖, ρ_S, v_t, k = 5; no literal underscore reaches a figure."""
    out = str(text)
    for pattern, repl in _MATH:
        out = pattern.sub(repl, out)
    return out.replace("$ $", " ")


def _check_stem(name: str) -> None:
    if not name or "/" in name or "\\" in name or Path(name).suffix in {".pdf", ".png", ".svg", ".md", ".tex"}:
        raise ValueError(f"figure/table name must be a bare stem like 'fig2_binding', got {name!r}")


def save_figure(fig, name: str, figures_dir: str | os.PathLike, formats=("pdf", "png")) -> list[Path]:
    """Write `figures_dir/name.pdf` and `name.png` (dpi 200), byte-identical across runs."""
    _check_stem(name)
    _freeze_layout(fig)
    out = []
    for fmt in formats:
        buf = io.BytesIO()
        fig.savefig(buf, format=fmt, dpi=200, metadata=_METADATA.get(fmt, {}),
                    bbox_inches="tight", pad_inches=SAVE_PAD)
        out.append(atomic_write_bytes(Path(figures_dir) / f"{name}.{fmt}", buf.getvalue()))
    return out


# Decimals of a figure fraction kept when the layout is frozen: 1e-9 of a 7-inch figure is
# a ten-thousandth of a PDF point, far below what the files print.
_LAYOUT_DECIMALS = 9


def _freeze_layout(fig) -> None:
    """Run the figure's layout engine once, round every axes' box and switch the engine off.

    The constrained-layout solver returns positions whose last bits depend on Python's hash
    order (they changed with PYTHONHASHSEED), and the PDF prints six decimals of a point, so
    now and then a file changed by one digit. Rounded boxes are the same bits in every process.
    """
    import numpy as np

    if fig.get_layout_engine() is None:
        return
    fig.draw_without_rendering()
    for ax in fig.axes:
        ax.set_position(np.round(ax.get_position().bounds, _LAYOUT_DECIMALS).tolist(), which="both")
    fig.set_layout_engine("none")


def panel(ax, letter: str, title: str = "", **kw) -> None:
    """The one panel-label style: bold letter (A, B, C), then the panel's title, top left."""
    ax.set_title(f"{letter}  {title}" if letter and title else letter or title, loc="left",
                 fontweight="bold", **kw)


# --------------------------------------------------------------------------- tables

_TEX_ESCAPES = {
    "\\": r"\textbackslash{}", "&": r"\&", "%": r"\%", "$": r"\$", "#": r"\#", "_": r"\_",
    "{": r"\{", "}": r"\}", "~": r"\textasciitilde{}", "^": r"\textasciicircum{}",
}
# Symbols our cells use; mapped to math so the .tex compiles without extra packages.
_TEX_SYMBOLS = {
    "±": r"$\pm$", "−": r"$-$", "×": r"$\times$", "≈": r"$\approx$", "≤": r"$\leq$",
    "≥": r"$\geq$", "→": r"$\rightarrow$", "‖": r"$\|$", "Δ": r"$\Delta$", "ρ": r"$\rho$",
    "σ": r"$\sigma$", "τ": r"$\tau$", "λ": r"$\lambda$", "²": r"$^2$", "†": r"$^\dagger$",
}
_NUM = r"[+\-−]?(?:\d+\.?\d*|\.\d+)(?:[eE][+\-]?\d+)?%?"
_NUMERIC_CELL = re.compile(rf"^{_NUM}(?: ± {_NUM})?$")


def tex_escape(text: str) -> str:
    """Escape LaTeX specials and map the few unicode symbols we use to math."""
    return "".join(_TEX_ESCAPES.get(c) or _TEX_SYMBOLS.get(c) or c for c in str(text))


def _tex_cell(cell: str) -> str:
    cell = str(cell)
    if _NUMERIC_CELL.match(cell):  # "-0.042 ± 0.086" -> "$-0.042 \pm 0.086$"
        body = cell.replace("−", "-").replace("±", r"\pm").replace("%", r"\%")
        return f"${body}$"
    return tex_escape(cell)


def _md_cell(cell: str) -> str:
    return str(cell).replace("|", r"\|").replace("\n", " ")


def _bold_md(cell: str) -> str:
    return f"**{cell}**"


def _bold_tex(cell: str) -> str:
    tex = _tex_cell(cell)
    return f"$\\mathbf{{{tex[1:-1]}}}$" if tex.startswith("$") and tex.endswith("$") else f"\\textbf{{{tex}}}"


def write_table(name: str, header: list[str], rows: list[list[str]],
                figures_dir: str | os.PathLike, caption: str = "", bold=()) -> list[Path]:
    """Write `name.md` (GitHub pipe table, caption bold on the first line) and `name.tex`
    (a booktabs `table` with \\caption and \\label{tab:NAME}, ready to \\input into a LaTeX
    document). Cells are strings, formatted by the caller; `bold`: (row, column) indices of the
    best values, set in bold in both files as the paper's tables do."""
    _check_stem(name)
    header = [str(h) for h in header]
    rows = [[str(c) for c in r] for r in rows]
    for i, r in enumerate(rows):
        if len(r) != len(header):
            raise ValueError(f"row {i} of table {name!r} has {len(r)} cells, header has {len(header)}")
    bold = {(int(i), int(j)) for i, j in bold}

    md = []
    if caption:
        md += [f"**{_md_cell(caption)}**", ""]
    md.append("| " + " | ".join(_md_cell(h) for h in header) + " |")
    md.append("|" + "|".join("---" for _ in header) + "|")
    md += ["| " + " | ".join(_bold_md(_md_cell(c)) if (i, j) in bold else _md_cell(c) for j, c in enumerate(r)) + " |"
           for i, r in enumerate(rows)]

    numeric = [bool(rows) and all(_NUMERIC_CELL.match(r[j]) for r in rows) for j in range(len(header))]
    align = "".join("r" if n else "l" for n in numeric)
    tex = ["% Generated by uwm.style.write_table; do not edit by hand. Needs \\usepackage{booktabs}.",
           r"\begin{table}", r"\centering"]
    if caption:
        tex.append(f"\\caption{{{tex_escape(caption.replace(chr(10), ' '))}}}")
    tex += [f"\\label{{tab:{name}}}", f"\\begin{{tabular}}{{{align}}}", r"\toprule",
            " & ".join(tex_escape(h) for h in header) + r" \\", r"\midrule"]
    tex += [" & ".join(_bold_tex(c) if (i, j) in bold else _tex_cell(c) for j, c in enumerate(r)) + r" \\"
            for i, r in enumerate(rows)]
    tex += [r"\bottomrule", r"\end{tabular}", r"\end{table}"]

    d = Path(figures_dir)
    return [atomic_write_text(d / f"{name}.md", "\n".join(md) + "\n"),
            atomic_write_text(d / f"{name}.tex", "\n".join(tex) + "\n")]
