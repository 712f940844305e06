"""Experiment `collapse`: its plots and prose on synthetic data (`synthetic.py`)."""
from __future__ import annotations

from uwm.experiments.collapse import plots as collapse_plots
from synthetic import collapse


def test_collapsed_count_and_threshold_from_rule():
    data = collapse()
    assert collapse_plots.collapse_thresholds(data) == (0.05, 2.0)
    header, rows = collapse_plots.table_collapse(data)
    gru = rows[[r[0] for r in rows].index("GRU")]
    assert gru[header.index("collapsed seeds")] == "3/3"  # rank 1.5 < 2 on every seed
