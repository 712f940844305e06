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
from uwm import numbers, plots, prose, style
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


def test_error_bars_are_the_bootstrap_interval():
    from matplotlib.figure import Figure as F

    ax = F().subplots()
    v = [0.1, 0.5, 0.3, 0.9]
    plots._errorbar_points(ax, 0, v, "black")
    seg = ax.collections[-1].get_segments()[0]  # the error bar's vertical line
    iv = ustats.interval(v)
    assert sorted(seg[:, 1]) == pytest.approx([iv["low"], iv["high"]])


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


def test_plotting_code_never_shows_saves_or_picks_a_backend():
    src = "".join(inspect.getsource(m) for m in [plots, *(_module(e, "plots") for e in BUILDERS)])
    for bad in ("plt.", "savefig", "matplotlib.use(", "import matplotlib.pyplot", "from matplotlib import pyplot"):
        assert bad not in src, bad
