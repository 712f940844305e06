"""What a reader sees in the figures: the paper's values as grey diamonds, one legend under the
panels, one panel-label style, unbounded ΔR² on a symlog axis with nothing clipped, no matplotlib
warnings. (Sizes, fonts, overlaps and colours of every committed figure: tests/test_figure_style.py.)"""
from __future__ import annotations

import json
import re
import warnings

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.lines import Line2D

from uwm import diagrams, model, style
from uwm import plots
from uwm.experiments.ablations import plots as ablations_plots
from uwm.experiments.action_binding import plots as action_binding_plots
from uwm.experiments.blind_rollout import plots as blind_rollout_plots
from uwm.experiments.collapse import plots as collapse_plots
from uwm.experiments.context_probe import plots as context_probe_plots
from synthetic import ablations, action_binding, blind_rollout, collapse, context_probe


@pytest.fixture(autouse=True)
def _style():
    style.apply()


def _diamonds_at(ax, value, tol=1e-9):
    """Paper markers (grey diamonds, `style.PAPER`) drawn at `value` on either axis."""
    out = []
    for line in ax.lines:
        if isinstance(line, Line2D) and line.get_marker() == style.PAPER_MARKER:
            out += [xy for xy in np.asarray(line.get_xydata()) if np.isclose(xy, value, atol=tol).any()]
    return out


def _legend_texts(fig):
    return [t.get_text() for leg in fig.legends for t in leg.texts]


def test_paper_numbers_come_from_the_committed_file(tmp_path):
    rows = [{"id": "context_probe.uwm", "mean": 0.123, "std": 0.01}, {"id": "h1h0.teacher", "value": 0.456},
            {"id": "text.only", "text": "no number"}]
    (tmp_path / "paper_reported.json").write_text(json.dumps({"provenance": {}, "rows": rows}))
    p = plots.paper_numbers(tmp_path)
    assert p == {"context_probe.uwm": (0.123, 0.01), "h1h0.teacher": (0.456, None)}
    real = plots.paper_numbers()  # the committed file has both figures' references
    assert "h1h0.counterfactual" in real and "context_probe.lstm" in real


def test_fig4_marks_the_paper_values():
    paper = {"context_probe.uwm": (0.123, 0.02), "context_probe.lstm": (0.789, None)}
    fig = context_probe_plots.fig4_context_probe(context_probe(), paper=paper)
    ax = fig.axes[0]
    assert _diamonds_at(ax, 0.123) and _diamonds_at(ax, 0.789)
    assert style.PAPER_LABEL in _legend_texts(fig) and style.MEAN_LABEL in _legend_texts(fig)
    none = context_probe_plots.fig4_context_probe(context_probe(), paper={})  # no paper, no diamond, no key
    assert not _diamonds_at(none.axes[0], 0.123) and style.PAPER_LABEL not in _legend_texts(none)
    default = context_probe_plots.fig4_context_probe(context_probe())  # the committed numbers
    assert _diamonds_at(default.axes[0], plots.paper_numbers()["context_probe.uwm"][0])


def test_paper_values_where_the_paper_gives_them():
    """Fig. 2B/C, Fig. 3B and the ablations draw the committed paper numbers by default."""
    p = plots.paper_numbers()
    fig = action_binding_plots.fig2_action_binding(action_binding())
    assert _diamonds_at(fig.axes[1], p["hs.correct"][0]) and _diamonds_at(fig.axes[2], p["indicator.uwm_cf.correct"][0])
    fig = blind_rollout_plots.fig3_blind_rollout(blind_rollout())
    assert _diamonds_at(fig.axes[1], p["delta_r2.lstm.k3"][0])
    fig = ablations_plots.fig_s3_ablations(ablations())
    assert _diamonds_at(fig.axes[1], p["supervised.h63.wrong"][0])


def test_fig2_marks_the_paper_values_and_keeps_legends_off_the_data():
    paper = {"h1h0.teacher": (0.0321, None), "h1h0.counterfactual": (1.234, 0.15)}
    fig = action_binding_plots.fig2_action_binding(action_binding(), paper=paper)
    a, b, c = fig.axes[:3]
    assert _diamonds_at(a, 0.0321) and _diamonds_at(a, 1.234)
    assert b.get_legend() is None and c.get_legend() is None
    assert fig.legends, "B and C share one legend outside the axes"


def test_one_legend_under_the_panels():
    for fig in (action_binding_plots.fig_ratio_curves(action_binding()),
                action_binding_plots.fig2_action_binding(action_binding()),
                blind_rollout_plots.fig3_blind_rollout(blind_rollout())):
        renderer = FigureCanvasAgg(fig).get_renderer()
        fig.draw(renderer)
        assert len(fig.legends) == 1 and all(ax.get_legend() is None for ax in fig.axes)
        leg = fig.legends[0].get_window_extent(renderer)
        assert all(leg.y1 <= ax.get_window_extent().y0 + 1 for ax in fig.axes), "the legend sits under the panels"


def _seed_offsets(ax):
    return np.concatenate([np.asarray(c.get_offsets(), float).reshape(-1, 2) for c in ax.collections
                           if len(c.get_offsets())])


def test_wide_delta_r2_on_a_symlog_axis_nothing_clipped():
    data = blind_rollout()
    for r in data["rows"]:
        if r["model"] != "uwm":
            r["delta_r2"] = {k: v * 1e30 for k, v in r["delta_r2"].items()}
    fig = blind_rollout_plots.fig3_blind_rollout(data)
    b = fig.axes[1]
    assert b.get_yscale() == "symlog" and b.yaxis.get_transform().linthresh == 1.0
    lo, hi = b.get_ylim()
    ys = _seed_offsets(b)[:, 1]
    assert lo <= ys.min() and ys.max() <= hi, "every seed within the axis"
    assert style.MEDIAN_LABEL in _legend_texts(fig)


def test_full_state_probe_symlog_too():
    data = ablations()
    for r in data.get("full_state", []):
        if r["model"] != "uwm_cf":
            r["blind_mean_r2"] = -6.9e36
    fig = ablations_plots.fig_s3_ablations(data)
    c = fig.axes[2]
    assert c.get_yscale() == "symlog" and c.get_ylim()[0] <= -6.9e36


def test_rank_zero_sits_at_zero_on_a_linear_axis():
    data = collapse()
    data["rows"][0]["effective_rank"] = 0.0
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        fig = collapse_plots.fig_s2_collapse(data)
        fig.canvas.draw()
    ax = fig.axes[0]
    assert ax.get_xscale() == "linear" and ax.get_xlim()[0] == 0
    assert (_seed_offsets(ax)[:, 0] == 0).any()


def _titles(fig):
    return [t for ax in fig.axes for t in (ax.get_title(loc="left"),) if t]


def test_one_panel_label_style_everywhere():
    figs = [action_binding_plots.fig2_action_binding(action_binding()), blind_rollout_plots.fig3_blind_rollout(blind_rollout()),
            ablations_plots.fig_s3_ablations(ablations())]
    for fig in figs:
        for ax in fig.axes:
            t = ax.title if ax.get_title(loc="left") == "" else ax._left_title
            if t.get_text():
                assert re.match(r"^[A-Z](  |$)", t.get_text()), t.get_text()
                assert t.get_fontweight() in ("bold", 700)
    src = open(diagrams.__file__, encoding="utf-8").read()
    assert not re.search(r'set_title\(r?"\([a-z]\)', src), "diagrams use style.panel, not '(a)' titles"


def test_architecture_draws_what_runs():
    assert model.UWMConfig().head == "none", "update diagrams.architecture_figure's default"
    texts = lambda f: " ".join(t.get_text() for t in f.axes[0].texts)  # noqa: E731
    assert "optional" in texts(diagrams.architecture_figure())
    assert "optional" not in texts(diagrams.architecture_figure(head="mlp"))


def test_tex_table_has_caption_label_and_bold_best(tmp_path):
    rows = [["correct", "0.0082 ± 0.0012"], ["wrong", "0.0114 ± 0.0021"], ["commutator ratio", "0.001 ± 0.0"]]
    header = ["condition", "HS distance"]
    bold = plots.best_cells("table1_action_controls", header, rows)
    assert bold == {(0, 1)}  # the commutator row does not compete
    md, tex = style.write_table("table1_action_controls", header, rows, tmp_path, caption="HS 5% & more", bold=bold)
    body = tex.read_text()
    assert r"\begin{table}" in body and r"\end{table}" in body
    assert r"\caption{HS 5\% \& more}" in body and r"\label{tab:table1_action_controls}" in body
    assert r"$\mathbf{0.0082 \pm 0.0012}$" in body and r"$0.0114 \pm 0.0021$" in body
    assert "| **0.0082 ± 0.0012** |" in md.read_text()


def test_best_cells_leaves_ties_and_unknown_tables_plain():
    header, rows = ["c", "a", "b"], [["correct", "0.5 ± 0.1", "0.3"], ["wrong", "0.5 ± 0.2", "0.1"]]
    assert plots.best_cells("table2_indicator", header, rows) == {(0, 2)}
    assert plots.best_cells("ours_table_collapse", header, rows) == set()
