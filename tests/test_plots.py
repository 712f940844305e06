"""Every experiment's figures, tables and prose on small synthetic data files (`synthetic.py`),
and the shared plotting helpers (`uwm.plots`, `uwm.prose`).

Synthetic, not trained: the whole module runs in a few seconds. What one experiment alone
shows is tested in `tests/experiments/test_<experiment>.py`.
"""
from __future__ import annotations

import importlib
import inspect

import matplotlib.pyplot as plt
import numpy as np
import pytest
from matplotlib.figure import Figure

from uwm import stats as ustats
from uwm import numbers, paths, plots, prose, style
from uwm.experiments.action_binding import plots as action_binding_plots
from uwm.experiments.blind_rollout import plots as blind_rollout_plots
from uwm.experiments.context_probe import plots as context_probe_plots
from synthetic import BUILDERS, SEEDS, action_binding, blind_rollout, context_probe


def _module(exp: str, part: str):
    """The `plots` or `prose` module of experiment `exp`."""
    return importlib.import_module(f"uwm.experiments.{exp}.{part}")


# (experiment, figure function, number of axes)
FIGURES = [("invariants", "fig_s1_invariants", 5), ("collapse", "fig_s2_collapse", 1),
           ("context_probe", "fig4_context_probe", 1), ("blind_rollout", "fig3_blind_rollout", 2),
           ("action_binding", "fig2_action_binding", 3), ("action_binding", "fig_ratio_curves", 2),
           ("ablations", "fig_s3_ablations", 3)]
TABLES = [("invariants", "table_s1_invariants"), ("collapse", "table_collapse"),
          ("collapse", "table_s1_anticollapse"), ("collapse", "table_lstm_protocols"),
          ("context_probe", "table_context_probe"),
          ("blind_rollout", "table3_delta_r2"), ("blind_rollout", "table_blind_r2"),
          ("action_binding", "table1_action_controls"), ("action_binding", "table2_indicator"),
          ("action_binding", "table_indicator_all"),
          ("action_binding", "table_indicator_diagnostics"), ("action_binding", "table_target_latents"),
          ("action_binding", "table_task_diagnostics"), ("ablations", "table_s2_lstm_cf_tuning"),
          ("ablations", "table_s3_supervised_control"), ("ablations", "table_full_state")]
SUMMARIES = {"invariants": "invariants_summary", "collapse": "collapse_summary",
             "context_probe": "context_probe_summary", "blind_rollout": "blind_rollout_summary",
             "action_binding": "action_binding_summary", "ablations": "ablations_summary"}


@pytest.fixture(autouse=True)
def _style():
    style.apply()
    yield
    plt.close("all")


@pytest.mark.parametrize("seeds", [SEEDS, [42]], ids=["3 seeds", "1 seed"])
@pytest.mark.parametrize("exp, name, n_axes", FIGURES, ids=[f[1] for f in FIGURES])
def test_figure_returns_figure_with_axes(exp, name, n_axes, seeds, tmp_path):
    fig = getattr(_module(exp, "plots"), name)(BUILDERS[exp](seeds=seeds))
    assert isinstance(fig, Figure)
    assert len(fig.axes) == n_axes
    (png,) = style.save_figure(fig, name, tmp_path, formats=("png",))  # draws: layout errors surface
    assert png.stat().st_size > 1000
    assert plt.get_fignums() == [], "figures must not register with pyplot"


@pytest.mark.parametrize("seeds", [SEEDS, [42]], ids=["3 seeds", "1 seed"])
@pytest.mark.parametrize("exp, name", TABLES, ids=[t[1] for t in TABLES])
def test_table_rows_match_header(exp, name, seeds, tmp_path):
    data = BUILDERS[exp](seeds=seeds)
    header, rows = getattr(_module(exp, "plots"), name)(data)
    assert rows and all(len(r) == len(header) for r in rows)
    assert all(isinstance(c, str) for r in rows for c in r)
    style.write_table(name, header, rows, tmp_path, caption=_module(exp, "prose").caption(name, data))
    assert (tmp_path / f"{name}.md").exists() and (tmp_path / f"{name}.tex").exists()


def test_mean_std_is_over_seeds_with_ddof_1():
    data = context_probe()
    header, rows = context_probe_plots.table_context_probe(data)
    uwm = [r["probe_r2"] for r in data["rows"] if r["model"] == "uwm"]
    cell = rows[[r[0] for r in rows].index("UWM")][header.index(f"probe R² (all {len(uwm)} seeds)")]
    iv = ustats.interval(uwm)
    assert cell == (numbers.fmt_pm(np.mean(uwm), np.std(uwm, ddof=1), 3)
                    + f" [{numbers.fmt_pm(iv['low'], None, 3)}, {numbers.fmt_pm(iv['high'], None, 3)}]")


def test_paper_matched_tables_show_the_papers_seeds_beside_all_seeds():
    from uwm import experiments

    seeds = list(experiments.REPORTING_SEEDS)
    data = context_probe(seeds=seeds)
    header, rows = context_probe_plots.table_context_probe(data)
    i_paper, i_all = header.index("probe R² (paper's 5 seeds)"), header.index("probe R² (all 10 seeds)")
    assert i_all == i_paper + 1 and "seeds (paper's 5 seeds)" in header
    uwm = {r["seed"]: r["probe_r2"] for r in data["rows"] if r["model"] == "uwm"}
    row = rows[[r[0] for r in rows].index("UWM")]
    first5 = [uwm[s] for s in experiments.PAPER_SEEDS_5]
    assert row[i_paper].startswith(numbers.fmt_pm(np.mean(first5), np.std(first5, ddof=1), 3) + " [")
    assert row[i_all].startswith(numbers.fmt_pm(np.mean(list(uwm.values())), np.std(list(uwm.values()), ddof=1), 3))
    assert "parameters" in header  # a column equal on both seed sets, without a mean, stays single
    h3, _ = blind_rollout_plots.table3_delta_r2(blind_rollout(seeds=seeds))
    assert "k = 1 (paper's 3 seeds)" in h3 and "k = 1 (all 10 seeds)" in h3


def test_error_bars_are_the_bootstrap_interval_or_the_iqr():
    from matplotlib.figure import Figure as F

    v = [0.1, 0.5, 0.3, 0.9]
    ax = F().subplots()
    plots.points(ax, 0, v, "uwm")
    seg = ax.collections[-1].get_segments()[0]  # the error bar's vertical line
    iv = ustats.interval(v)
    assert sorted(seg[:, 1]) == pytest.approx([iv["low"], iv["high"]])
    ax = F().subplots()
    plots.points(ax, 0, v, "uwm", how="median")
    seg = ax.collections[-1].get_segments()[0]
    assert sorted(seg[:, 1]) == pytest.approx(list(np.percentile(v, [25, 75])))
    assert all(a.get_gid() == "model:uwm" for a in [*ax.lines, *ax.collections])


def test_a_model_is_drawn_from_the_style_table():
    from matplotlib.figure import Figure as F

    ax = F().subplots()
    plots.points(ax, 0, [0.1, 0.2, 0.3], "uwm_teacher")
    plots.points(ax, 1, [0.1, 0.2, 0.3], "lstm_cf_h63")
    teacher, lstm = (ln for ln in ax.lines if ln.get_marker() not in ("_", "|"))
    assert teacher.get_marker() == style.MODEL_STYLES["uwm"].marker and teacher.get_markerfacecolor() == "white"
    assert teacher.get_color() == style.MODEL_STYLES["uwm"].color
    assert lstm.get_marker() == style.MODEL_STYLES["lstm"].marker
    assert lstm.get_markerfacecolor() == style.MODEL_STYLES["lstm"].color


def test_one_seed_has_no_std():
    _, rows = blind_rollout_plots.table3_delta_r2(blind_rollout(seeds=[42]))
    assert "±" not in rows[0][1]


@pytest.mark.parametrize("exp", list(SUMMARIES))
def test_summaries_state_the_profile(exp):
    fn = getattr(_module(exp, "prose"), SUMMARIES[exp])
    paper, smoke = fn(BUILDERS[exp]()), fn(BUILDERS[exp](profile="smoke"))
    assert isinstance(paper, str) and prose.SMOKE_WARNING not in paper and "profile `paper`" in paper
    assert smoke.startswith(prose.SMOKE_WARNING)
    assert "smoke-profile numbers prove only that the code runs" in smoke


def test_report_table_is_markdown():
    header, rows = action_binding_plots.table2_indicator(action_binding())
    md = prose.table(header, rows, "cap")
    assert md.splitlines()[0] == "**cap**" and md.count("\n") == len(rows) + 3


def test_show_table_writes_the_table_and_returns_what_the_cell_shows(tmp_path):
    """`prose.show_table` is a notebook's table cell: the files `style.write_table` writes (the
    paper's tables with their best cells in bold) and the captioned Markdown table it shows."""
    from IPython.display import Markdown

    header, rows = blind_rollout_plots.table3_delta_r2(blind_rollout())
    shown, expected = tmp_path / "shown", tmp_path / "expected"
    shown.mkdir()
    expected.mkdir()
    cell = prose.show_table("table3_delta_r2", (header, rows), shown, "cap", after="more")
    bold = plots.best_cells("table3_delta_r2", header, rows)
    assert bold
    style.write_table("table3_delta_r2", header, rows, expected, "cap", bold=bold)
    for ext in ("md", "tex"):
        assert (shown / f"table3_delta_r2.{ext}").read_bytes() == (expected / f"table3_delta_r2.{ext}").read_bytes()
    assert isinstance(cell, Markdown) and cell.data == prose.table(header, rows, "cap") + "\n\nmore"
    assert prose.show_table("ours_table_x", (header, rows), shown, "cap").data == prose.table(header, rows, "cap")
    assert "**" not in (shown / "ours_table_x.md").read_text(encoding="utf-8").split("\n", 2)[2]  # no bold


@pytest.mark.parametrize("exp", list(SUMMARIES))
def test_an_experiments_caption_is_the_shared_rule_on_its_own_words(exp):
    own, data = _module(exp, "prose"), BUILDERS[exp]()
    for name, template in own.CAPTIONS.items():
        assert own.caption(name, data) == prose.caption(template, data, getattr(_module(exp, "plots"), name, None))
    assert own.caption("no_such_table", data) == ""
    paper_matched = [n for n in own.CAPTIONS if getattr(getattr(_module(exp, "plots"), n, None), "paper_vs_all", 0)]
    assert all("on the paper's seeds" in own.caption(n, data) for n in paper_matched)


def test_plotting_code_never_shows_saves_or_picks_a_backend():
    src = "".join(inspect.getsource(m) for m in [plots, *(_module(e, "plots") for e in BUILDERS)])
    for bad in ("plt.", "savefig", "matplotlib.use(", "import matplotlib.pyplot", "from matplotlib import pyplot"):
        assert bad not in src, bad


# ------------------------------------------------------------------ the multiverse (notebook 07)

LONG_STATISTIC = "HS distance of the final predicted state to the correct counterfactual target, correct actions"


def _universe(label, verdict, choices, values=None, statistic=LONG_STATISTIC):
    u = {"label": label, "verdict": verdict, "choices": {"obs_phase": 0, "filter_tying": "none",
                                                          "target_projection": "none", **choices}}
    if values is not None:
        u.update(statistic=statistic, values=values, mean=float(np.mean(values)))
    return u


def _mapped(cid, values=True, verdicts=("reproduced", "reproduced", "not reproduced", "partly"), **extra):
    worlds = [("default", {}), ("obs_phase=2, filter_tying=h0", {"obs_phase": 2, "filter_tying": "h0"}),
              ("target_projection=orbit", {"target_projection": "orbit"}), ("probe=raw_cv", {"probe": "raw_cv"})]
    us = [_universe(label, v, ch, [0.2 + i, 0.3 + i, 0.4 + i] if values else None)
          for i, ((label, ch), v) in enumerate(zip(worlds, verdicts))]
    return {"id": cid, "holds_in": {"reproduced": sum(v == "reproduced" for v in verdicts), "tried": len(us),
                                    "seeds": [42, 123, 456], "universes": us},
            "interval": {"paper": 0.5} if values else None, **extra}


MAPPED = [_mapped("ladder-7", values=False, supports=["action-controls", "commutator"]),
          _mapped("retrieval", values=False), _mapped("action-controls"), _mapped("commutator")]


def test_multiverse_table_leaves_out_claims_without_a_statistic():
    from uwm.experiments.multiverse import plots as mv, prose as mv_prose

    header, rows = mv.table_multiverse(MAPPED)
    assert {r[0] for r in rows} == {"action-controls", "commutator"}  # no row that is "—" throughout
    assert all(r[header.index("mean")] != plots.MISSING for r in rows)
    note = mv_prose.table_note(MAPPED)
    assert "`ladder-7` (derived from `action-controls`, `commutator`)" in note and "`retrieval`" in note
    assert "`commutator` (" not in note and "`action-controls` (" not in note
    assert "holds them all" in mv_prose.table_note(MAPPED[2:])


def test_multiverse_summary_separates_universes_by_semicolons():
    """A universe's label holds commas, so a list of universes is joined by semicolons."""
    from uwm.experiments.multiverse import prose as mv_prose

    text = mv_prose.multiverse_summary([
        _mapped("commutator"),
        _mapped("action-term", verdicts=("partly", "reproduced", "reproduced", "reproduced")),
        _mapped("delta-r2", verdicts=("reproduced",) * 4),
        _mapped("retrieval", values=False, verdicts=("partly",) * 4)])
    lines = text.splitlines()
    assert "reproduced in 2 of 4 universes (`default`; `obs_phase=2, filter_tying=h0`)" in lines[0]
    assert "(all but `default`)" in lines[1]
    assert "reproduced in 4 of 4 universes (every one)" in lines[2]
    assert lines[3] == "- `retrieval`: reproduced in 0 of 4 universes."


def test_multiverse_figure_labels_fit_beside_their_panels(tmp_path):
    """Every statistic label is shown whole, wrapped on words, within its panel's height and
    clear of every other panel; the strip shows every axis a universe chooses on."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    from uwm.experiments.multiverse import plots as mv

    fig = mv.fig_multiverse(MAPPED)
    style.save_figure(fig, "ours_fig_multiverse", tmp_path, formats=("png",))
    renderer = FigureCanvasAgg(fig).get_renderer()
    tops = [ax for ax in fig.axes if ax.get_ylabel()]
    assert len(tops) == len(mv.multiverse_claims(MAPPED)) == 2
    for ax in tops:
        label = ax.yaxis.label
        assert "…" not in label.get_text() and " ".join(label.get_text().split()) == LONG_STATISTIC
        assert max(len(line) for line in label.get_text().splitlines()) <= mv.LABEL_WIDTH
        box, own = label.get_window_extent(renderer), ax.get_window_extent(renderer)
        assert own.y0 - 1 <= box.y0 and box.y1 <= own.y1 + 1, "the label is taller than its panel"
        assert not [o for o in fig.axes if o is not ax and box.overlaps(o.get_window_extent(renderer))]
    strips = [ax for ax in fig.axes if not ax.get_ylabel()]
    assert [t.get_text() for t in strips[0].get_yticklabels()] == ["phase", "tying", "probe", "target"]


def test_profile_note_falls_back_to_the_files_seeds():
    """A data file without per-seed rows (the multiverse's) keeps its seeds at top level."""
    import json

    data = {"experiment": "multiverse", "profile": "paper", "seeds": [42, 123, 456], "universes": [],
            "provenance": {"command": "python -m uwm run multiverse --profile paper"}}
    assert prose.profile_note(data) == ("Data: `multiverse`, profile `paper`, seeds 42, 123, 456 "
                                        "(`python -m uwm run multiverse --profile paper`).")
    committed = json.loads((paths.DATA / "multiverse.json").read_text(encoding="utf-8"))
    assert "rows" not in committed and committed["seeds"]  # the structure this note reads
    assert f"seeds {', '.join(map(str, committed['seeds']))}" in prose.profile_note(committed)
    rows = context_probe(seeds=[42, 123])  # rows present: their seeds, in the file's order
    assert "seeds 42, 123," in prose.profile_note(rows)
    assert "seeds not recorded" in prose.profile_note({"experiment": "x", "profile": "paper"})


def test_context_probe_p_value_is_printed_as_the_audit_prints_it():
    from uwm.experiments.context_probe import prose as cp_prose

    data = context_probe(seeds=SEEDS)
    _, p = context_probe_plots.welch_p(data)
    assert f"p = {numbers.fmt(p)} (" in cp_prose.context_probe_reading(data)


def _tuning(protocol="tuned"):
    recipe = {"lr": 1e-3, "warmup": 10, "tau": 0.99, "tau_schedule": "constant", "regulariser": "ema_only",
              "reg_on": "projection", "reg_weight": 0.0, "head_norm": "none", "head_act": "gelu",
              "weight_decay": 1e-5, "grad_clip": None}
    trials = [{"number": n, "value": 0.1 * n, "per_seed": [{"collapsed": n == 0}], "recipe": recipe} for n in range(3)]
    return {"config": {"sampler": "TPE (optuna x), seed s + trial number", "uwm_settings_count": 2,
                       "objective": "o"}, "chosen": {"protocol": protocol, "trial": 2}, "trials": trials}


def test_lstm_tuning_summary_names_the_sampler_once_and_where_the_other_protocol_is():
    from uwm.experiments.lstm_tuning import prose as tuning_prose

    text = tuning_prose.lstm_tuning_summary(_tuning())
    assert "sampler TPE (optuna x), seed s + trial number;" in text and "TPE, TPE" not in text
    assert "The other protocol (`vector_protocol=authors`) is a universe of the multiverse (notebook 07)." in text
    here = tuning_prose.lstm_tuning_summary(_tuning("authors"), in_multiverse=True)
    assert "notebook 07" not in here and "(`vector_protocol=tuned`) is one of the universes mapped below." in here


def test_the_multiverse_strips_show_only_axes_a_universe_moves():
    """An axis every mapped universe leaves at its default (the regime, in the multiverse's
    own view) gets no strip; an axis one universe moves keeps its strip."""
    from uwm.experiments.multiverse import plots as mp

    base = {"obs_phase": 0, "probe": "standardised", "regime": "default"}
    us = [{"label": "default", "choices": base}, {"label": "obs_phase=2", "choices": {**base, "obs_phase": 2}},
          {"label": "probe=raw_cv", "choices": {**base, "probe": "raw_cv"}}]
    assert mp._axes([{"holds_in": {"universes": us}}]) == ["obs_phase", "probe"]
