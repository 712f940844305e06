"""Experiment `action_binding`: its plots and prose on synthetic data (`synthetic.py`)."""
from __future__ import annotations

import pytest

from uwm import plots
from uwm.experiments.action_binding import plots as action_binding_plots
from uwm.experiments.action_binding import prose as action_binding_prose
from synthetic import action_binding


def test_optional_protocols_come_and_go():
    for protos in [("counterfactual", "teacher"), ("teacher", "counterfactual", "teacher_frozen_h1", "odd"),
                   ("counterfactual",)]:
        data = action_binding(protocols=protos)
        fig = action_binding_plots.fig2_action_binding(data)
        ticks = [t.get_text() for t in fig.axes[0].get_yticklabels()]
        assert ticks[0] == ("teacher-forced" if "teacher" in protos else "counterfactual")
        assert len(ticks) == len(protos)
        action_binding_plots.fig_ratio_curves(data)
        assert "‖H1‖/‖H0‖" in action_binding_prose.action_ratio(data)


def test_protocol_labels_say_what_a_variant_changes():
    data = action_binding()
    assert action_binding_plots.protocol_label(data, "teacher_small_h1", ", ") == "teacher-forced, H1 init 0.0003, wd 0.001"
    assert action_binding_plots.protocol_label(data, "teacher_online_future", ", ") == "teacher-forced, online sees future"
    assert action_binding_plots.protocol_label(data, "cf_lr1e-3", ", ") == "counterfactual, lr 0.001 (1 seed)"
    assert action_binding_plots.protocols(data) == ["teacher", "teacher_small_h1", "teacher_online_future", "counterfactual",
                                       "cf_lr1e-3", "cf_mlp_head"]
    assert plots.label("uwm_teacher_small_h1") == "UWM-TF (small H1)"
    assert plots.label("lstm_cf_matched") == "LSTM-CF (matched)"


def test_table2_keeps_the_paper_comparison_all_models_elsewhere():
    data = action_binding()
    header, _ = action_binding_plots.table2_indicator(data)
    # every model of the table on every seed (as compute writes it): each mean column twice
    assert header == ["condition"] + [f"{m} ({which})" for m in ("UWM-CF", "LSTM-CF", "LSTM-CF (matched)", "UWM-TF")
                                      for which in ("paper's 3 seeds", "all 3 seeds")]
    _, rows = action_binding_plots.table_indicator_all(data)
    assert len(rows) == len({r["model"] for r in data["indicator"]})
    assert rows[-1][1] == "3" and "±" in rows[-1][2]  # uwm_teacher_small_h1: every seed


def test_missing_optional_keys_show_as_dash():
    data = action_binding()
    for r in data["indicator"]:
        del r["conditions"]["shuffled_time"]["latent_distance_to_target"]
        del r["target_effective_rank"]
    _, rows = action_binding_plots.table_indicator_diagnostics(data)
    assert any(plots.MISSING in r for r in rows)
    _, rows = action_binding_plots.table_target_latents(data)
    assert rows[0][2] == plots.MISSING
    action_binding_plots.fig2_action_binding(data)


def test_lstm_one_class_collapse_is_reported():
    text = action_binding_prose.action_indicator(action_binding())
    assert "One-class predictions in 15 of 15" in text  # lstm_cf: 3 seeds × 5 conditions


def _commutator_finding(ratio: float):
    from uwm.audit import rules
    from uwm.experiments.action_binding import claims  # noqa: F401  (registers the rule)

    data = action_binding()
    for r in data["rows"]:
        r["commutator_ratio"] = ratio
    return rules.REGISTRY["commutator"].rule(rules.Data({"action_binding": data}), rules.Paper.load())


def test_the_commutator_claim_compares_in_the_authors_convention():
    """The paper's value is the authors' comm_relative, ‖[H0,H1]‖/(2‖H0‖‖H1‖) (protocol §4): our
    ratio is divided by the factor their records imply before the comparison, and both
    conventions are shown."""
    from uwm import authors
    from uwm.audit import rules

    n = authors.commutator_scale()
    f = _commutator_finding(0.6)
    assert f.numbers == {"mean": pytest.approx(0.6 / n), "mean_without_factor": pytest.approx(0.6), "factor": n}
    assert f.comparison[0]["values"] == pytest.approx([0.6 / n] * 3) and f.comparison[0]["paper_mean"] == 0.68
    assert f"‖[H0,H1]‖/({n}‖H0‖‖H1‖) 0.300" in f.ours and "‖[H0,H1]‖/(‖H0‖‖H1‖) 0.600" in f.ours
    assert f"({n}‖H0‖‖H1‖)" in rules.REGISTRY["commutator"].paper[0][0]  # the label states the factor it uses
    assert f.verdict == rules.REPRODUCED
    # 0.3 is within half a decade of the paper's 0.68, 0.15 is not: the convention decides the verdict
    assert _commutator_finding(0.3).verdict == rules.PARTLY


def test_the_battery_prose_shows_both_commutator_conventions():
    from uwm import authors

    text = action_binding_prose.action_battery(action_binding())
    n = authors.commutator_scale()
    assert "‖[H0,H1]‖/(‖H0‖‖H1‖) 0.60 ± 0.00" in text
    assert f"‖[H0,H1]‖/({n}‖H0‖‖H1‖) 0.30 ± 0.00 in the authors' convention" in text
