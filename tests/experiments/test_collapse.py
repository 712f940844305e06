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


def test_lstm_protocols_name_the_default_and_mark_a_protocol_it_already_has():
    data = collapse()
    data["config"]["lstm_default"] = {"vector_protocol": "tuned", "regulariser": "ema_barlow", "lr": 0.00127}
    data["lstm_protocols"][1]["same_as_default"] = True
    header, rows = collapse_plots.table_lstm_protocols(data)
    first = rows[0]
    assert first[0] == "default (tuned protocol)" and first[1] == "regulariser=ema_barlow, lr=0.0013"
    assert rows[1][1] == "default + lr=0.001" and "(= default" not in rows[1][0]
    assert rows[2][0].startswith("no_ema (= default")
    del data["config"]["lstm_default"]  # an older file without the record: no invented label
    assert collapse_plots.table_lstm_protocols(data)[1][0][0] == "default"


def test_tuning_transfer_counts_collapsed_seeds_as_zero():
    from uwm.experiments.collapse import prose

    data = collapse()
    lstm = [r for r in data["rows"] if r["model"] == "lstm"]
    for r in lstm:
        r.update(probe_r2=0.5, effective_rank=8.0, collapsed=False)
    lstm[0].update(probe_r2=0.01, collapsed=True)  # collapsed by R²: scores 0
    tuning = {"seeds": [9001, 9002, 9003], "chosen": {"protocol": "tuned", "objective": 0.9}}
    text = prose.tuning_transfer(data, tuning)
    mean = 0.5 * (len(lstm) - 1) / len(lstm)
    assert "0.900 on the 3 validation seeds" in text and f"1 of {len(lstm)} seeds collapsed" in text
    assert f"{mean:.3f}" in text and "optimistic" in text
    tuning["chosen"]["objective"] = 0.1  # the reporting seeds do better: no such remark
    assert "optimistic" not in prose.tuning_transfer(data, tuning)
