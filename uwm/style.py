"""One figure style for every notebook, byte-stable figure files, Markdown + LaTeX tables.

Never selects a backend: notebooks use the inline one, unit tests set Agg in conftest.
"""

from __future__ import annotations

import io
import os
import re
from pathlib import Path

from .provenance import atomic_write_bytes, atomic_write_text

# Okabe-Ito palette (colour-blind safe); one colour per model across all figures.
COLORS = {
    "uwm": "#0072B2",            # blue
    "lstm": "#D55E00",           # vermillion
    "lstm_residual": "#E69F00",  # orange: the LSTM family stays warm
    "gru": "#009E73",            # bluish green
    "ortho": "#CC79A7",          # reddish purple
    "mlp": "#56B4E9",            # sky blue
    "supervised": "#000000",     # black
    "baseline": "#999999",       # grey: no-predictor / majority-class references
}

# Two-column paper: a column is ~3.4 in wide, text is ~7 in.
COLUMN_WIDTH = 3.4
TEXT_WIDTH = 7.0

RC = {
    "font.family": "DejaVu Sans",  # bundled with matplotlib: no findfont fallbacks
    "font.size": 7,
    "axes.titlesize": 8,
    "axes.labelsize": 7,
    "xtick.labelsize": 6,
    "ytick.labelsize": 6,
    "legend.fontsize": 6,
    "legend.frameon": False,
    "figure.titlesize": 8,
    "figure.figsize": (COLUMN_WIDTH, 2.4),
    "figure.dpi": 150,
    "axes.linewidth": 0.6,
    "axes.spines.top": False,
    "axes.spines.right": False,
    "lines.linewidth": 1.0,
    "lines.markersize": 3,
    "xtick.major.width": 0.6,
    "ytick.major.width": 0.6,
    "grid.linewidth": 0.4,
    "pdf.fonttype": 42,  # embed TrueType: text stays editable/searchable
    "svg.hashsalt": "uwm",  # fixed SVG ids
    "savefig.dpi": 200,
}

# Metadata that would otherwise change on every save (dates, software strings).
_METADATA = {"pdf": {"CreationDate": None}, "png": {"Software": None}, "svg": {"Date": None}}


def apply() -> None:
    """Set the shared rcParams (call once at the top of every notebook)."""
    import matplotlib as mpl
    from cycler import cycler

    mpl.rcParams.update(RC)
    mpl.rcParams["axes.prop_cycle"] = cycler(color=list(COLORS.values()))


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
                    bbox_inches="tight", pad_inches=0.02)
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
