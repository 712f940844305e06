"""Figures, tables and report text on small synthetic data files with the experiments' schema.

Synthetic, not trained: the whole module runs in a few seconds. Each builder below mirrors the
payload of one experiment (`uwm/experiments/<experiment>/compute.py`, rows per seed), with string
keys for horizons as JSON has them.
"""
from __future__ import annotations

import importlib
import inspect
import zlib

import matplotlib.pyplot as plt
import numpy as np
import pytest
from matplotlib.figure import Figure

from uwm import stats as ustats
from uwm import numbers, plots, prose, style
from uwm.experiments.action_binding import plots as action_binding_plots
from uwm.experiments.action_binding import prose as action_binding_prose
from uwm.experiments.blind_rollout import plots as blind_rollout_plots
from uwm.experiments.collapse import plots as collapse_plots
from uwm.experiments.context_probe import plots as context_probe_plots

SEEDS = [42, 123, 456]


def _module(exp: str, part: str):
    """The `plots` or `prose` module of experiment `exp`."""
    return importlib.import_module(f"uwm.experiments.{exp}.{part}")

UWM_CFG = {"d_sys": 8, "d_env": 2}


def _rng(tag: str):
    return np.random.default_rng(zlib.crc32(tag.encode()))  # not hash(): salted per process


def _base(name, seeds, profile="paper", **extra):
    return {"experiment": name, "profile": profile, "seeds": list(seeds),
            "provenance": {"command": f"python -m uwm run {name} --profile {profile}"}, **extra}


def invariants(seeds=SEEDS, profile="paper"):
    rng, n = _rng("inv"), 31
    rows = []
    for s in seeds:
        for dtype, eps in (("complex64", 1e-7), ("complex128", 1e-15)):
            drift = lambda: list(np.r_[0, rng.uniform(0.1, 1, n - 1) * eps])  # noqa: E731
            per = {"spectrum_drift": drift(), "purity_drift": drift(), "entropy_drift": drift(),
                   "purity": [0.07] * n, "entropy": [2.7] * n,
                   "reduced_purity": list(0.13 + rng.normal(0, 1e-3, n)),
                   "reduced_entropy": list(2.0 + rng.normal(0, 1e-2, n)),
                   "hs_from_start": list(np.r_[0, rng.uniform(0, 0.1, n - 1)]),
                   "reduced_hs_from_start": list(np.r_[0, rng.uniform(0, 0.05, n - 1)]),
                   "trace_error": [eps] * n, "min_eigenvalue": [-eps] * n}
            rows.append({"seed": s, "dtype": dtype, "n_states": 8,
                         "max_spectrum_drift": max(per["spectrum_drift"]),
                         "max_purity_drift": max(per["purity_drift"]),
                         "max_entropy_drift": max(per["entropy_drift"]), "per_step": per})
    return _base("invariants", seeds, profile, steps=list(range(n)), rows=rows,
                 config={"train": {"steps": 5000, "horizon": 5, "uwm": UWM_CFG}, "n_states": 8, "n_steps": 30})


def _collapse_row(rng, r2, rank, **kw):
    r2, rank = float(r2 + rng.normal(0, 0.02)), float(rank * rng.uniform(0.9, 1.1))
    return {"probe_r2": r2, "effective_rank": rank, "pairwise_distance": float(rng.uniform(0.1, 5)),
            "latent_dim": 12, "collapsed": r2 < 0.05 or rank < 2, **kw}


def collapse(seeds=SEEDS, profile="paper"):
    rng = _rng("col")
    spec = {"uwm": (0.9, 40), "lstm": (0.88, 8), "gru": (0.3, 1.5), "ortho": (0.2, 5), "mlp": (0.01, 6)}
    rows = [_collapse_row(rng, *spec[m], model=m, seed=s, parameters=6000) for m in spec for s in seeds]
    regs = ["none", "contrastive", "ema_only", "ema_vicreg", "ema_barlow", "ema_logdet"]
    sweep = [_collapse_row(rng, 0.95, 40, regulariser=g, seed=s) for g in regs for s in seeds]
    rows = [{**r, "final_loss": 0.5} for r in rows]
    lstm_protocols = [_collapse_row(rng, 0.1, 1.2, protocol=p, seed=seeds[0], overrides={"lr": 1e-3},
                                    final_loss=1e-9) for p in ("lr_1e-3", "no_ema")]
    return _base("collapse", seeds, profile, rows=rows, sweep=sweep, lstm_protocols=lstm_protocols,
                 rule="collapsed when probe R² < 0.05 or effective rank < 2.0",
                 config={"train": {"steps": 5000}, "encoders": list(spec), "regularisers": regs})


def context_probe(seeds=SEEDS, profile="paper"):
    rng = _rng("ctx")
    mean = {"uwm": 0.9, "lstm": 0.89, "ortho": 0.25, "gru": 0.2, "mlp": 0.02}
    rows = [{"model": m, "seed": s, "probe_r2": float(mu + rng.normal(0, 0.03)),
             "parameters": {"encoder": 1000, "predictor": 500, "total": 6000}}
            for m, mu in mean.items() for s in seeds]
    welch = {"t": 0.4, "p": 0.7} if len(seeds) > 1 else {"t": None, "p": None}
    return _base("context_probe", seeds, profile, rows=rows, welch={"uwm_vs_lstm": welch},
                 config={"train": {"steps": 5000}})


def blind_rollout(seeds=SEEDS, profile="paper", horizons=(1, 3, 5, 10, 20), retrieval=(1, 3, 5, 10)):
    rng = _rng("blind")
    rows = []
    for m in ("uwm", "lstm_mlp", "lstm_residual"):
        for s in seeds:
            teacher = {str(k): float(rng.uniform(0.5, 0.9)) for k in horizons}
            blind = {str(k): float(v - rng.uniform(0, 0.5)) for k, v in teacher.items()}
            rows.append({"model": m, "seed": s, "parameters": 6000, "teacher_r2": teacher, "blind_r2": blind,
                         "delta_r2": {k: teacher[k] - blind[k] for k in teacher},
                         "retrieval": {str(k): float(rng.uniform(0, 0.5)) for k in retrieval},
                         "retrieval_no_predictor": {str(k): float(rng.uniform(0, 0.1)) for k in retrieval},
                         "blind_target_distance": {str(k): 1.0 for k in horizons}})
    return _base("blind_rollout", seeds, profile, rows=rows, horizons=list(horizons),
                 retrieval_horizons=list(retrieval),
                 config={"train": {"steps": 5000, "horizon": 5}, "n_candidates": 500, "chance": 1 / 500})


CONDS = ["correct", "none", "shuffled_batch", "shuffled_time", "wrong"]
BATTERY = ["correct", "reversed", "base", "wrong", "shuffled_batch", "shuffled_time", "negated"]


def _indicator(rng, conds, one_class=False, **kw):
    def rep(acc, dist=True):
        out = {"accuracy": acc, "predicted_counts": [100, 0] if one_class else [48, 52],
               "mean_abs_margin": float(rng.uniform(0.5, 20))}
        if dist:
            out["latent_distance_to_target"] = float(rng.uniform(0.1, 2))
        return out
    return {"n_train": 1000, "n_eval": 100, "class_counts": [53, 47], "majority_accuracy": 0.53,
            "target": rep(float(rng.uniform(0.6, 0.9)), dist=False),
            "conditions": {c: rep(float(rng.uniform(0.5, 0.8))) for c in conds},
            "target_latent_spread": 1.0, **kw}


TEACHER_VARIANTS = {"teacher": {}, "teacher_small_h1": {"uwm": {"h1_init_scale": 3e-4}, "weight_decay": 1e-3},
                    "teacher_online_future": {"online_sees_future": True}}
CF_VARIANTS = {"cf_lr1e-3": {"lr": 1e-3}, "cf_mlp_head": {"uwm": {"head": "mlp"}}}


def action_binding(seeds=SEEDS, profile="paper",
                   protocols=("counterfactual", "teacher", "teacher_small_h1", "teacher_online_future",
                              "cf_lr1e-3", "cf_mlp_head")):
    rng = _rng("ab")
    rows = [{"model": "uwm", "protocol": p, "seed": s, "h1_h0_ratio": float(rng.uniform(0.02, 1.2)),
             "ratio_curve": [[0, 1.0], [50, 0.8], [99, float(rng.uniform(0.02, 1.2))]],
             "commutator_ratio": 0.6, "h1_init_scale": 0.1, "weight_decay": 1e-5, "parameters": 6924}
            for p in protocols for s in (seeds[:1] if p.startswith("cf_") else seeds)]
    models = ["uwm_cf", "lstm_cf", "lstm_cf_matched", "uwm_teacher"] + [
        f"uwm_{p}" for p in protocols if p not in ("counterfactual", "teacher")]
    indicator = [{"model": m, "seed": s, "parameters": 6000, "target_effective_rank": 10.0,
                  **_indicator(rng, CONDS, one_class=m == "lstm_cf")}
                 for m in models for s in (seeds[:1] if m.startswith("uwm_cf_") else seeds)]
    battery = [{"model": m, "seed": s, "commutator_ratio": 0.6,
                "hs_distance": {c: float(rng.uniform(0.008, 0.013)) for c in BATTERY}}
               for m in ("uwm_cf", "uwm_teacher") for s in seeds]
    task = {"oracle_flip_share": {c: 0.1 for c in ("none", "reversed", "negated", "wrong", "shuffled_batch",
                                                     "shuffled_time")},
            "n": 2000, "class_counts": [1028, 972], "last_token_accuracy": 0.57}
    return _base("action_binding", seeds, profile, rows=rows, indicator=indicator, battery=battery, task=task,
                 config={"counterfactual": {"steps": 5000, "env": {"horizon": 5}}, "conditions": CONDS,
                         "battery": BATTERY, "teacher_variants": TEACHER_VARIANTS, "cf_variants": CF_VARIANTS})


def ablations(seeds=SEEDS, profile="paper"):
    rng = _rng("abl")
    tuning = [[12, 3e-4], [32, 1e-4], [63, 1e-3], [255, 1e-3]]
    conds = ["correct", "wrong", "none", "shuffled_batch"]
    rows = [{"hidden": h, "lr": lr, "seed": s, "parameters": 6262, **_indicator(rng, conds)}
            for h, lr in tuning for s in seeds]
    sup = [{"hidden": h, "seed": s, "parameters": 1311, "correct": float(rng.uniform(0.9, 1)),
            "wrong": float(rng.uniform(0.8, 0.9))} for h in (12, 63, 255) for s in seeds]
    comp = lambda: {"target": float(rng.uniform(0, 1)), "blind": float(rng.uniform(-1, 1))}  # noqa: E731
    fs = [{"model": m, "seed": s, "target_mean_r2": 0.8, "blind_mean_r2": float(rng.uniform(0, 0.5)),
           "per_component": {"position": comp(), "velocity": comp()},
           "blind_velocity_sign_accuracy": 0.7, "target_velocity_sign_accuracy": 0.9}
          for m in ("uwm_cf", "lstm_cf_h12", "lstm_cf_h63") for s in seeds]
    return _base("ablations", seeds, profile, rows=rows, supervised=sup, full_state=fs,
                 config={"tuning": tuning, "supervised_hidden": [12, 63, 255], "conditions": conds,
                         "lstm": {"steps": 5000}})


BUILDERS = {"invariants": invariants, "collapse": collapse, "context_probe": context_probe,
            "blind_rollout": blind_rollout, "action_binding": action_binding, "ablations": ablations}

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


def test_delta_r2_table_reads_string_horizons():
    data = blind_rollout()
    header, rows = blind_rollout_plots.table3_delta_r2(data)
    assert header == ["model"] + [f"k = {k} ({which})" for k in (1, 3, 5, 10, 20)
                                  for which in ("paper's 3 seeds", "all 3 seeds")]
    assert [r[0] for r in rows] == ["UWM", "LSTM+MLP", "LSTM+residual"]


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


def test_collapsed_count_and_threshold_from_rule():
    data = collapse()
    assert collapse_plots.collapse_thresholds(data) == (0.05, 2.0)
    header, rows = collapse_plots.table_collapse(data)
    gru = rows[[r[0] for r in rows].index("GRU")]
    assert gru[header.index("collapsed seeds")] == "3/3"  # rank 1.5 < 2 on every seed


def test_lstm_one_class_collapse_is_reported():
    text = action_binding_prose.action_indicator(action_binding())
    assert "One-class predictions in 15 of 15" in text  # lstm_cf: 3 seeds × 5 conditions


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
