import hashlib
import inspect
import json
import os
import re
import subprocess
import sys

import matplotlib
import matplotlib.pyplot as plt
import pytest

from uwm import paths, style

MODELS = ("uwm", "lstm", "gru", "ortho", "mlp", "lstm_residual", "supervised", "uwm_orbit", "lstm_matched", "lie",
          "transformer", "ssm", "ode")

# A script run in fresh interpreters (different hash seeds) to compare bytes across processes.
SCRIPT = """
import sys, hashlib, matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt
from uwm import style
style.apply()
fig, ax = plt.subplots()
ax.plot([0, 1, 2], [1, 0.5, 2], label="UWM ± σ", color=style.COLORS["uwm"])
ax.set_xlabel("horizon k"); ax.set_title("ΔR²"); ax.legend()
for p in style.save_figure(fig, "fig", sys.argv[1]):
    print(p.suffix, hashlib.sha256(p.read_bytes()).hexdigest())
"""

# The multiverse figure (constrained layout, 18 sub-grids) drawn from the committed data's
# claims. Before its layout was frozen, about one hash seed in ten gave a PDF one digit apart
# (which seeds depends on the environment), hence four seeds; the layout test below is exact.
MULTIVERSE_SCRIPT = """
import sys, json, hashlib, matplotlib
matplotlib.use("Agg")
from uwm import style
from uwm.experiments.multiverse import plots
style.apply()
fig = plots.fig_multiverse(json.load(open(sys.argv[1])))
for p in style.save_figure(fig, "fig", sys.argv[2]):
    print(p.suffix, hashlib.sha256(p.read_bytes()).hexdigest())
"""


def make_fig():
    style.apply()
    fig, ax = plt.subplots()
    for i, m in enumerate(MODELS):
        ax.plot([0, 1, 2], [i, i + 1, i * 0.5], label=m, color=style.COLORS[m])
    ax.set_title("ΔR² vs horizon")
    ax.legend()
    return fig


def test_save_figure_writes_pdf_and_png(tmp_path):
    fig = make_fig()
    out = style.save_figure(fig, "fig_test", tmp_path / "figs")
    plt.close(fig)
    assert out == [tmp_path / "figs" / "fig_test.pdf", tmp_path / "figs" / "fig_test.png"]
    assert out[0].read_bytes().startswith(b"%PDF")
    assert out[1].read_bytes().startswith(b"\x89PNG")
    assert sorted(p.name for p in (tmp_path / "figs").iterdir()) == ["fig_test.pdf", "fig_test.png"]


def test_save_figure_is_byte_identical_twice(tmp_path):
    fig = make_fig()
    a = [p.read_bytes() for p in style.save_figure(fig, "f", tmp_path / "a")]
    other = make_fig()  # saving something else in between must not matter
    style.save_figure(other, "g", tmp_path / "a")
    b = [p.read_bytes() for p in style.save_figure(fig, "f", tmp_path / "b")]
    plt.close("all")
    assert a == b


def test_save_figure_no_volatile_metadata(tmp_path):
    fig = make_fig()
    pdf, png = (p.read_bytes() for p in style.save_figure(fig, "f", tmp_path))
    plt.close(fig)
    assert b"CreationDate" not in pdf
    assert b"Software" not in png and b"tEXt" not in png


@pytest.mark.slow
def test_save_figure_identical_across_processes(tmp_path):
    hashes = []
    for seed, sub in (("1", "a"), ("2", "b")):
        env = {**os.environ, "PYTHONHASHSEED": seed, "PYTHONPATH": str(paths.ROOT)}
        env.pop("MPLBACKEND", None)
        out = subprocess.run([sys.executable, "-c", SCRIPT, str(tmp_path / sub)],
                             capture_output=True, text=True, env=env, check=True, timeout=120)
        hashes.append(out.stdout)
    assert hashes[0] == hashes[1] and hashes[0].count("\n") == 2


@pytest.mark.slow
def test_constrained_layout_identical_across_hash_seeds(tmp_path):
    # the committed audit output (`.ci/figures-unchanged` holds it to the data): a figure with
    # many labels, without computing the whole audit again here
    claims = paths.FIGURES / "claims.json"
    procs = []
    for seed in ("0", "4", "5", "9"):
        env = {**os.environ, "PYTHONHASHSEED": seed, "PYTHONPATH": str(paths.ROOT)}
        env.pop("MPLBACKEND", None)
        procs.append(subprocess.Popen([sys.executable, "-c", MULTIVERSE_SCRIPT, str(claims), str(tmp_path / seed)],
                                      stdout=subprocess.PIPE, text=True, env=env))
    hashes = [p.communicate(timeout=120)[0] for p in procs]
    assert all(p.returncode == 0 for p in procs)
    assert len(set(hashes)) == 1 and hashes[0].count("\n") == 2


def test_save_figure_freezes_the_layout(tmp_path):
    fig = plt.figure(layout="constrained")
    ax = fig.add_subplot()
    style.save_figure(fig, "f", tmp_path)
    plt.close(fig)
    assert fig.get_layout_engine() is None or type(fig.get_layout_engine()).__name__ == "PlaceHolderLayoutEngine"
    # rounded to the last bit that x1 - x0 can hold (the box stores corners, bounds subtract them)
    assert all(abs(round(v, style._LAYOUT_DECIMALS) - v) < 1e-15 for v in ax.get_position().bounds)


def test_bad_names_rejected(tmp_path):
    fig = make_fig()
    for bad in ("", "a/b", "fig.pdf"):
        with pytest.raises(ValueError):
            style.save_figure(fig, bad, tmp_path)
    plt.close(fig)
    assert list(tmp_path.iterdir()) == []


def test_apply_sets_rcparams_not_backend():
    backend = matplotlib.get_backend()
    style.apply()
    rc = matplotlib.rcParams
    assert rc["font.family"] == ["DejaVu Sans"]
    assert rc["svg.hashsalt"] == "uwm"
    assert rc["font.size"] <= 8
    assert matplotlib.get_backend() == backend


def test_library_never_selects_a_backend():
    src = inspect.getsource(style)
    assert "matplotlib.use(" not in src and "mpl.use(" not in src and "MPLBACKEND" not in src


def test_colors_cover_models_and_are_distinct():
    for m in MODELS:
        assert re.fullmatch(r"#[0-9A-Fa-f]{6}", style.COLORS[m]), m
    chosen = [style.COLORS[m].lower() for m in MODELS]
    assert len(set(chosen)) == len(chosen)


def test_write_table_markdown(tmp_path):
    md, tex = style.write_table("tab1", ["model", "R²"], [["uwm_cf", "0.901 ± 0.032"], ["a|b", "1"]],
                                tmp_path, caption="Context probe")
    assert (md.name, tex.name) == ("tab1.md", "tab1.tex")
    assert md.read_text() == (
        "**Context probe**\n\n"
        "| model | R² |\n"
        "|---|---|\n"
        "| uwm_cf | 0.901 ± 0.032 |\n"
        "| a\\|b | 1 |\n"
    )


def test_write_table_tex_escapes(tmp_path):
    rows = [["lstm_cf 5% & #1 $x$ {a} ~ ^", "-0.042 ± 0.086"], ["h=63", "0.867"]]
    _, tex = style.write_table("t", ["name_1", "ΔR²"], rows, tmp_path)
    body = tex.read_text()
    assert r"lstm\_cf 5\% \& \#1 \$x\$ \{a\} \textasciitilde{} \textasciicircum{}" in body
    assert r"$-0.042 \pm 0.086$" in body
    assert r"name\_1 & $\Delta$R$^2$ \\" in body
    assert r"\begin{tabular}{lr}" in body
    for cmd in (r"\toprule", r"\midrule", r"\bottomrule", r"\end{tabular}"):
        assert cmd in body
    # every data line has the same number of column separators as the header
    lines = [ln for ln in body.splitlines() if ln.endswith(r"\\")]
    assert len(lines) == 3 and all(ln.count(" & ") == 1 for ln in lines)


def test_write_table_rejects_ragged_rows(tmp_path):
    with pytest.raises(ValueError, match="row 1"):
        style.write_table("t", ["a", "b"], [["1", "2"], ["3"]], tmp_path)
    assert list(tmp_path.iterdir()) == []


def test_tex_escape_backslash_first():
    assert style.tex_escape("a\\b_c") == r"a\textbackslash{}b\_c"


@pytest.mark.parametrize("label, expected", [
    ("‖[H0,H1]‖/(‖H0‖‖H1‖)", r"$\|[H_0,H_1]\|/(\|H_0\|\,\|H_1\|)$"),                 # ours
    ("‖[H0,H1]‖/(2‖H0‖‖H1‖), UWM-JEPA", r"$\|[H_0,H_1]\|/(2\|H_0\|\,\|H_1\|)$, UWM-JEPA"),  # the authors'
    ("ΔR² at k = 5", r"$\Delta R^2$ at $k=5$"),
    ("‖H1‖/‖H0‖ of ρ_S", r"$\|H_1\|/\|H_0\|$ of $\rho_S$"),
])
def test_math_puts_every_symbol_in_mathtext(label, expected):
    """A data label's symbols become mathtext; none is left as a literal ‖, ρ or underscore."""
    assert style.math(label) == expected
