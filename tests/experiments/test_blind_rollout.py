"""Experiment `blind_rollout`: its plots and prose on synthetic data (`synthetic.py`)."""
from __future__ import annotations

from uwm.experiments.blind_rollout import plots as blind_rollout_plots
from synthetic import blind_rollout


def test_delta_r2_table_reads_string_horizons():
    data = blind_rollout()
    header, rows = blind_rollout_plots.table3_delta_r2(data)
    assert header == ["model"] + [f"k = {k} ({which})" for k in (1, 3, 5, 10, 20)
                                  for which in ("paper's 3 seeds", "all 3 seeds")]
    assert [r[0] for r in rows] == ["UWM", "LSTM+MLP", "LSTM+residual"]
