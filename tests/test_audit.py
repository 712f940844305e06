"""The claim audit on synthetic data folders: no training, a few seconds.

`paper_like()` builds data files that satisfy every rule (every claim `reproduced`); each test
then breaks one relation, switches the profile to smoke, removes or corrupts a file, and checks
the verdict that follows.
"""
from __future__ import annotations

import copy
import dataclasses
import json
import re
import tokenize

import pytest

from uwm import audit, cli, datafile, paths
from uwm.audit import rules
from uwm.env import ACTIONS
from uwm.train import TrainConfig

FIXED_IDS = [f"ladder-{i}" for i in range(1, 9)] + [
    "theorem", "invariants", "collapse-rule", "anti-collapse", "context-probe", "delta-r2", "retrieval",
    "action-term", "commutator", "action-controls", "indicator-uwm-cf", "indicator-lstm-cf", "lstm-cf-tuning",
    "supervised-control", "full-state-probe"]
REQUIRED_FIELDS = ("id", "claim", "paper", "ours", "rule", "verdict", "profile", "notebook", "evidence")
STABILITY_FIELDS = ("stability", "verdict_paper_seeds", "verdict_all_seeds", "n_seeds", "interval", "holds_in",
                    "fragile")
S3, S5 = [42, 123, 456], [42, 123, 456, 789, 2024]
N = 500


# ------------------------------------------------------------------ synthetic data

def _file(name, profile="paper", seeds=S3, **payload):
    return {"experiment": name, "profile": profile, "seeds": seeds,
            "provenance": {"profile": profile, "seeds": seeds, "git_commit": "unknown", "config": {}},
            **payload}


def _jitter(base, i, step=0.004):
    return base + step * (i - 1)


def _indicator(acc: dict, i: int, one_class=False, target=0.9):
    pred = [N, 0] if one_class else [250, 250]
    return {"n_train": 1000, "n_eval": N, "class_counts": [265, 235], "majority_accuracy": 0.53,
            "target": {"accuracy": target, "predicted_counts": [260, 240]},
            "conditions": {c: {"accuracy": a if one_class else _jitter(a, i), "predicted_counts": pred,
                               "mean_abs_margin": 1.0, "latent_distance_to_target": 0.1} for c, a in acc.items()}}


def _rollout_row(model, seed, ks, blind, delta, **extra):
    """A rollout row whose ΔR² is its teacher R² minus its blind R², as compute writes them."""
    teacher = [b + d for b, d in zip(blind, delta)]
    return {"model": model, "seed": seed, "blind_r2": dict(zip(ks, blind)), "teacher_r2": dict(zip(ks, teacher)),
            "delta_r2": {k: t - b for k, t, b in zip(ks, teacher, blind)}, **extra}


def paper_like() -> dict:
    """Data files (name -> payload) on which every rule says `reproduced`."""
    uwm_teacher = TrainConfig(model="uwm", target="teacher").to_dict()
    uwm_cf = TrainConfig(model="uwm", target="counterfactual").to_dict()
    d = {}
    d["theorem"] = _file("theorem", seeds=[0], config={"tolerances": {"numerical_abs": 1e-6, "aligned_abs": 1e-10,
                                                           "gap_neg": 1e-12, "s2": 1e-10, "at_min": 1e-9}},
                         rows=[{"d": dd, "pair": p, "seed": 0, "abs_err": 1e-12, "gap": 1e-13, "aligned_abs_err": 1e-15,
                                "s2_closed_form": 0.0, "s2_aligned_loss": 1e-16, "s2_numerical_min": 1e-14,
                                "haar_loss_min": 0.3, "closed_form": 0.1} for dd in (2, 4, 16) for p in range(3)],
                         summary=[], orbit={})
    inv_rows = []
    for s in S3:
        for dtype, drift in (("complex64", 1e-7), ("complex128", 1e-15)):
            inv_rows.append({"seed": s, "dtype": dtype, "n_states": 64, "max_spectrum_drift": drift,
                             "max_purity_drift": drift, "max_entropy_drift": 10 * drift, "h1_h0_ratio": 1.0,
                             "per_step": {"reduced_purity": [0.2 + 0.01 * k for k in range(31)]}})
    d["invariants"] = _file("invariants", config={"train": uwm_cf, "n_states": 64, "n_steps": 30},
                            steps=list(range(31)), rows=inv_rows)
    dash = {"uwm": 0.95, "lstm": 0.94, "gru": 0.3, "ortho": 0.4, "mlp": 0.02}
    rank = {"uwm": 10.0, "lstm": 8.0, "gru": 1.5, "ortho": 5.0, "mlp": 4.0}
    d["collapse"] = _file(
        "collapse", config={"train": uwm_teacher, "probe": "StandardScaler + Ridge(alpha=1.0)"},
        checks={"stop_gradient": {"ok": True, "text": "target encoder frozen, h⁺ carries no gradient", "n_models": 3}},
        rule="collapsed when probe R² < 0.05 or effective rank < 2.0",
        rows=[{"model": m, "seed": s, "probe_r2": _jitter(r2, i), "effective_rank": rank[m]}
              for m, r2 in dash.items() for i, s in enumerate(S3)],
        sweep=[{"regulariser": g, "seed": s, "probe_r2": _jitter(0.95, i), "effective_rank": 9.0}
               for g in ("none", "contrastive", "ema_only", "ema_vicreg", "ema_barlow", "ema_logdet")
               for i, s in enumerate(S3)])
    probe = {"uwm": [0.90, 0.93, 0.87, 0.92, 0.89], "lstm": [0.89, 0.91, 0.88, 0.90, 0.87],
             "ortho": [0.2, 0.3, 0.25, 0.1, 0.35], "gru": [0.1, 0.5, 0.0, 0.2, 0.3], "mlp": [0.0, 0.02, 0.05, 0.01, 0.0]}
    d["context_probe"] = _file("context_probe", seeds=S5, config={"window": 9},
                               rows=[{"model": m, "seed": s, "probe_r2": v} for m, vs in probe.items()
                                     for s, v in zip(S5, vs)], welch={})
    ks = ["1", "3", "5", "10", "20"]
    dr = {"uwm": [0.02, 0.07, 0.09, 0.0, 0.6], "lstm_mlp": [0.4, 0.7, 0.01, 0.06, 0.5],
          "lstm_residual": [0.3, 0.5, 0.2, 0.1, 0.4]}
    blind = {"uwm": [0.9, 0.8, 0.7, 0.5, -0.2], "lstm_mlp": [0.5, 0.2, 0.8, 0.4, -0.1],
             "lstm_residual": [0.6, 0.3, 0.6, 0.4, 0.0]}
    ret = {"uwm": [0.5, 0.4, 0.3, 0.2], "lstm_mlp": [0.05, 0.04, 0.03, 0.02], "lstm_residual": [0.1, 0.05, 0.04, 0.03]}
    d["blind_rollout"] = _file(
        "blind_rollout", config={}, horizons=[1, 3, 5, 10, 20], retrieval_horizons=[1, 3, 5, 10],
        rows=[_rollout_row(m, s, ks, [_jitter(v, i) for v in blind[m]], [_jitter(v, i) for v in dr[m]],
                           retrieval={k: _jitter(v, i) for k, v in zip(ks, ret[m])},
                           retrieval_no_predictor={k: 0.01 for k in ks[:4]})
              for m in dr for i, s in enumerate(S3)])
    ab_rows = []
    for i, s in enumerate(S3):
        ab_rows += [{"model": "uwm", "protocol": "counterfactual", "seed": s, "h1_h0_ratio": _jitter(1.0, i, 0.1),
                     "commutator_ratio": _jitter(0.68, i, 0.05)},
                    {"model": "uwm", "protocol": "teacher", "seed": s, "h1_h0_ratio": _jitter(0.03, i, 0.005),
                     "commutator_ratio": 0.5},
                    {"model": "uwm", "protocol": "teacher_small_h1", "seed": s, "h1_h0_ratio": 0.01,
                     "commutator_ratio": 0.5}]
    uwm_acc = {"correct": 0.77, "none": 0.73, "shuffled_batch": 0.686, "shuffled_time": 0.75, "wrong": 0.64}
    lstm_acc = {c: 0.53 for c in uwm_acc}
    hs = {"correct": 0.0082, "reversed": 0.0090, "base": 0.0096, "wrong": 0.0114, "shuffled_batch": 0.0115,
          "shuffled_time": 0.0091, "negated": 0.0132}
    d["action_binding"] = _file(
        "action_binding", config={"counterfactual": uwm_cf, "readout": "StandardScaler + LogisticRegression(C=1.0)",
                                  "n_eval": N, "actions": [int(a) for a in ACTIONS]},
        checks={"stop_gradient": {"ok": True, "text": "target encoder frozen, h⁺ carries no gradient", "n_models": 3}},
        rows=ab_rows,
        indicator=[{"model": "uwm_cf", "seed": s, **_indicator(uwm_acc, i)} for i, s in enumerate(S3)]
        + [{"model": "lstm_cf", "seed": s, **_indicator(lstm_acc, i, one_class=True, target=0.6)} for i, s in enumerate(S3)],
        battery=[{"model": "uwm_cf", "seed": s, "commutator_ratio": 0.68,
                  "hs_distance": {c: _jitter(v, i, 0.0001) for c, v in hs.items()}} for i, s in enumerate(S3)],
        task={"oracle_flip_share": {"wrong": 0.1}, "class_counts": [1060, 940]})
    # accuracies are whole numbers of the N examples, as the readout's counts allow
    tuning = {(12, 3e-4): (0.65, 0.532), (32, 1e-4): (0.62, 0.526), (63, 1e-3): (0.87, 0.48), (255, 1e-3): (0.57, 0.47)}
    d["ablations"] = _file(
        "ablations", config={"n_eval": N, "n_train": 1000},
        rows=[{"hidden": h, "lr": lr, "seed": s, "n_eval": N, "class_counts": [265, 235], "majority_accuracy": 0.53,
               "target": {"accuracy": tgt},
               "conditions": {c: {"accuracy": blind_acc, "predicted_counts": [250, 250]}
                              for c in ("correct", "wrong", "none", "shuffled_batch")}}
              for (h, lr), (tgt, blind_acc) in tuning.items() for s in S3],
        supervised=[{"hidden": h, "seed": s, "correct": _jitter(0.95, i), "wrong": _jitter(0.85, i)}
                    for h in (12, 63, 255) for i, s in enumerate(S3)],
        full_state=[{"model": m, "seed": s, "target_mean_r2": t, "blind_mean_r2": _jitter(b, i, 0.01),
                     "blind_velocity_sign_accuracy": _jitter(sign, i), "target_velocity_sign_accuracy": 0.9}
                    for m, t, b, sign in (("uwm_cf", 0.5, 0.29, 0.73), ("lstm_cf_h12", 0.4, -0.5, 0.53),
                                          ("lstm_cf_h63", 0.85, -1.0, 0.54)) for i, s in enumerate(S3)])
    # ours (docs/protocol.md §10): effects clear enough that every one of our rules says "holds"
    delta = {"uwm": (0.10, 0.20, 0.30), "uwm_orbit": (0.05, 0.10, 0.15), "lie": (0.08, 0.15, 0.25),
             "lstm_matched": (0.4, 0.6, 0.2)}
    share = {"uwm": 0.6, "uwm_orbit": 0.3, "lie": None, "lstm_matched": None}
    d["predictors"] = _file(
        "predictors", config={"models": {m: {} for m in delta}, "n_eval": N, "n_train": 1000},
        models=list(delta),
        rows=[{**_rollout_row(m, s, ("1", "3", "5"), [0.5, 0.3, 0.6], [_jitter(v, i, 0.01) for v in dr]),
               "parameters": 2048, "final_loss": 1.0, "action_ratio": None, "retrieval": {"1": 0.5},
               **({"spectrum_gap": {"5": _jitter(share[m], i, 0.01)}, "hs_sq": {"5": 1.0}} if share[m] else {})}
              for m, dr in delta.items() for i, s in enumerate(S3)],
        indicator=[{"model": m, "seed": s, "parameters": 2048, "action_ratio": None,
                    **_indicator({"correct": 0.8, "none": 0.6, "wrong": 0.62}, i)}
                   for m in delta for i, s in enumerate(S3)])
    d["belief"] = _file(
        "belief", config={"models": ["uwm", "lstm_matched"], "n_eval": N, "n_train": 1000, "horizons": [0]},
        posterior={"0": {"coverage_90": {"all": 0.9, "narrow": 0.9, "middle": 0.9, "wide": 0.9}, "mean_std_v": 0.1,
                         "mean_entropy": -3.0, "posterior_mean_v_r2": 0.99}},
        rows=[{"model": m, "seed": s, "parameters": 2048, "latent": "uwm" if m == "uwm" else "vector",
               "mean_v_r2": {"0": _jitter(0.9 if m == "uwm" else 0.6, i, 0.01)},
               "std_v_r2": {"0": _jitter(0.8 if m == "uwm" else 0.2, i, 0.01)}, "v_r2": {"0": 0.9},
               "entropy_spearman_joint": {"0": 0.5 if m == "uwm" else None},
               "entropy_spearman_reduced": {"0": _jitter(0.6, i, 0.01) if m == "uwm" else None},
               "coverage": {"0": {t: _jitter(c, i, 0.005) for t, c in
                                  (("all", 0.9), ("narrow", 0.87), ("middle", 0.9), ("wide", 0.93))}}}
              for m in ("uwm", "lstm_matched") for i, s in enumerate(S3)])
    leak = {"n": 1000, "class_balance": 0.5, "majority_accuracy": 0.5, "last_token_accuracy": 0.55,
            "last_tokens_accuracy": 0.6, "n_last": 3}
    good = {"uwm": {"dr": 0.1, "ctx": 0.9, "acc": 0.8, "post": 0.5}, "lstm": {"dr": 1.0, "ctx": 0.8, "acc": 0.6, "post": 0.2}}
    d["testbeds"] = _file(
        "testbeds", config={"models": ["uwm", "lstm"], "n_eval": N, "n_train": 1000, "horizons": [1, 3, 5],
                            "validation_seeds": [9001, 9002, 9003]},
        testbeds={t: {"label": "x", "training_testbed": t, "label_candidates": {"x": leak},
                      "diagnostics": {"leakage": leak, "flip_share": {"wrong": 0.3}, "n_actions": 3, "n_tokens": 5, "a0": 1}}
                  for t in ("ring", "cartpole", "pendulum")},
        rows=[{"testbed": t, "model": m, "seed": s, "context_r2": _jitter(g["ctx"], i, 0.01),
               "delta_r2": {k: _jitter(g["dr"], i, 0.01) for k in ("1", "3", "5")},
               "indicator": {"target": 0.9, "conditions": {"correct": _jitter(0.8, i, 0.01), "none": 0.7,
                                                           "shuffled_batch": _jitter(0.6, i, 0.01), "wrong": _jitter(0.6, i, 0.01)}},
               **({"belief": {"posterior_r2": _jitter(g["post"], i, 0.01),
                              **({"entropy_spearman": _jitter(0.6, i, 0.01)} if m == "uwm" else {})}} if t == "ring" else {})}
              for t in ("ring", "cartpole", "pendulum") for m, g in good.items() for i, s in enumerate(S3)])
    return d


def write(folder, files: dict):
    folder.mkdir(parents=True, exist_ok=True)
    for name, obj in files.items():
        (folder / f"{name}.json").write_text(json.dumps(obj), encoding="utf-8")
    return folder


def verdicts(folder) -> dict:
    return {c["id"]: c["verdict"] for c in audit.claims(folder)}


@pytest.fixture(scope="module")
def paper_dir(tmp_path_factory):
    return write(tmp_path_factory.mktemp("paper") / "data", paper_like())


@pytest.fixture(scope="module")
def paper_claims(paper_dir):
    return audit.claims(paper_dir)


# ------------------------------------------------------------------ basics

def test_ids_are_the_fixed_ones_ladder_first():
    ids = [c for c in audit.ORDERED]
    assert ids[:8] == FIXED_IDS[:8]
    assert set(FIXED_IDS) <= set(ids)
    assert len(ids) == len(set(ids))


def test_empty_folder_gives_no_data_everywhere(tmp_path):
    cl = audit.claims(tmp_path)
    assert [c["id"] for c in cl] == list(audit.ORDERED)
    assert {c["verdict"] for c in cl} == {"no data"}
    action = next(c for c in cl if c["id"] == "indicator-uwm-cf")
    assert "action_binding.json is missing" in action["reason"]


def test_paper_like_data_reproduce_every_claim(paper_claims):
    bad = {c["id"]: (c["verdict"], c["reason"]) for c in paper_claims if c["verdict"] != "reproduced"}
    assert not bad, bad
    assert all(c["profile"] == "paper" for c in paper_claims)
    assert all("rule_says" not in c for c in paper_claims)


def test_every_claim_carries_the_required_fields(paper_claims):
    for c in paper_claims:
        assert all(k in c for k in REQUIRED_FIELDS), c["id"]
        assert isinstance(c["paper"]["text"], str) and isinstance(c["ours"]["text"], str)
        assert c["rule"] and c["claim"] and "\n" not in c["claim"]
        assert c["verdict"] in audit.VERDICTS


def test_ours_states_mean_std_and_seeds(paper_claims):
    c = next(c for c in paper_claims if c["id"] == "indicator-uwm-cf")
    assert "seeds 42, 123, 456" in c["ours"]["text"]
    assert re.search(r"correct 0\.770 ± 0\.004", c["ours"]["text"])  # mean ± std (ddof 1) of 0.766 / 0.770 / 0.774
    assert c["paper"]["text"].startswith("correct 0.770 ± 0.011")


def test_rungs_say_which_claims_support_them(paper_claims):
    by = {c["id"]: c for c in paper_claims}
    assert by["ladder-5"]["supports"] == ["delta-r2", "retrieval"]
    assert "indicator-uwm-cf" in by["ladder-7"]["supports"]
    assert "implementation check" in by["ladder-1"]["rule"].lower()
    assert "target encoder frozen" in by["ladder-1"]["ours"]["text"]


# ------------------------------------------------------------------ broken relations

def _mutate(files, fn):
    files = copy.deepcopy(files)
    fn(files)
    return files


def _lstm_k1_below_uwm(f):
    for r in f["blind_rollout"]["rows"]:
        if r["model"] == "lstm_mlp":
            r["teacher_r2"]["1"] = r["blind_r2"]["1"] + 0.001
            r["delta_r2"]["1"] = r["teacher_r2"]["1"] - r["blind_r2"]["1"]


def _teacher_not_inert(f):
    for r in f["action_binding"]["rows"]:
        if r["protocol"].startswith("teacher"):
            r["h1_h0_ratio"] = 0.9


def _uwm_indicator_at_majority(f):
    for r in f["action_binding"]["indicator"]:
        if r["model"] == "uwm_cf":
            for c in r["conditions"].values():
                c["accuracy"] = 0.53


def _uwm_seed_collapses(f):
    f["collapse"]["rows"][0]["probe_r2"] = 0.01


def _a_protocol_always_collapses(f):
    for r in f["collapse"]["sweep"]:
        if r["regulariser"] == "ema_barlow":
            r["effective_rank"] = 1.0


def _correct_hs_largest(f):
    for r in f["action_binding"]["battery"]:
        r["hs_distance"]["correct"] = 0.02


def _commutes(f):
    for r in f["action_binding"]["rows"]:
        r["commutator_ratio"] = 0.001


def _uwm_context_much_better(f):
    for r in f["context_probe"]["rows"]:
        if r["model"] == "lstm":
            r["probe_r2"] -= 0.3


def _lstm_config_solves(f):
    for r in f["ablations"]["rows"]:
        if r["hidden"] == 63:
            r["conditions"]["correct"]["accuracy"], r["conditions"]["wrong"]["accuracy"] = 0.8, 0.7


def _supervised_fails(f):
    for r in f["ablations"]["supervised"]:
        r["correct"] = r["wrong"] = 0.53


def _drift_not_rounding(f):
    for r in f["invariants"]["rows"]:
        r["max_spectrum_drift"] = 0.01


def _drift_above_paper_bound(f):
    for r in f["invariants"]["rows"]:
        if r["dtype"] == "complex64":
            r["max_spectrum_drift"] = 1e-6


def _theorem_fails(f):
    for r in f["theorem"]["rows"]:
        r["abs_err"] = 1e-3


def _no_ema(f):
    for cfg in (f["collapse"]["config"]["train"], f["action_binding"]["config"]["counterfactual"]):
        cfg["tau"] = 0.0


def _stop_gradient_unrecorded(f):  # data files written before the check was recorded
    for name in ("collapse", "action_binding"):
        del f[name]["checks"]


def _stop_gradient_broken(f):
    f["action_binding"]["checks"]["stop_gradient"] = {"ok": False, "text": "gradient reaches the target branch"}


def _actions_unrecorded(f):
    del f["action_binding"]["config"]["actions"]


def _fully_observed(f):
    f["action_binding"]["config"]["counterfactual"]["env"]["stride"] = 1


def _retrieval_lost(f):
    for r in f["blind_rollout"]["rows"]:
        if r["model"] == "uwm":
            r["retrieval"] = {k: 0.001 for k in r["retrieval"]}


def _sign_lost(f):
    for r in f["ablations"]["full_state"]:
        if r["model"] == "uwm_cf":
            r["blind_velocity_sign_accuracy"] = 0.5


def _lstm_cf_solves(f):  # on one seed of three: seed-fragile, protocol §8
    correct = next(r for r in f["action_binding"]["indicator"] if r["model"] == "lstm_cf")["conditions"]["correct"]
    correct["accuracy"], correct["predicted_counts"] = 0.8, [265, 235]  # no longer all in one class


@pytest.mark.parametrize("break_it, expected", [
    (_lstm_k1_below_uwm, {"delta-r2": "not reproduced", "ladder-5": "partly"}),
    (_teacher_not_inert, {"teacher-forced-inert": "not reproduced", "ladder-6": "not reproduced",
                          "action-term": "partly"}),
    (_uwm_indicator_at_majority, {"indicator-uwm-cf": "not reproduced", "indicator-lstm-cf": "not reproduced",
                                  "ladder-7": "partly"}),
    (_uwm_seed_collapses, {"collapse-rule": "not reproduced"}),
    (_a_protocol_always_collapses, {"anti-collapse": "not reproduced"}),
    (_correct_hs_largest, {"action-controls": "not reproduced"}),
    (_commutes, {"commutator": "not reproduced"}),
    (_uwm_context_much_better, {"context-probe": "partly", "ladder-4": "partly", "ladder-8": "partly"}),
    (_lstm_config_solves, {"lstm-cf-tuning": "not reproduced"}),
    (_supervised_fails, {"supervised-control": "not reproduced"}),
    (_drift_not_rounding, {"invariants": "not reproduced", "ladder-2": "partly", "reduced-state": "not reproduced"}),
    (_drift_above_paper_bound, {"invariants": "partly"}),
    (_theorem_fails, {"theorem": "not reproduced"}),
    (_no_ema, {"ladder-1": "not reproduced"}),
    (_stop_gradient_unrecorded, {"ladder-1": "partly"}),
    (_stop_gradient_broken, {"ladder-1": "partly"}),
    (_actions_unrecorded, {"ladder-8": "partly"}),
    (_fully_observed, {"ladder-8": "partly"}),
    (_retrieval_lost, {"retrieval": "not reproduced", "ladder-5": "partly"}),
    (_sign_lost, {"full-state-probe": "not reproduced"}),
    (_lstm_cf_solves, {"indicator-lstm-cf": "partly"}),
], ids=lambda x: x.__name__.strip("_") if callable(x) else "")
def test_a_broken_relation_changes_the_verdict(tmp_path, break_it, expected):
    v = verdicts(write(tmp_path / "data", _mutate(paper_like(), break_it)))
    assert {k: v[k] for k in expected} == expected
    untouched = {k for k in v if k not in expected and v[k] != "reproduced"}
    assert untouched <= {c for c in v if c.startswith("ladder-")} | {"action-term", "indicator-lstm-cf", "long-horizon"}


def test_an_unrecorded_stop_gradient_is_said_not_guessed(tmp_path):
    """The audit judges the recorded check only: absent, the rung says so and gives `partly`."""
    out = {c["id"]: c for c in audit.claims(write(tmp_path / "data", _mutate(paper_like(), _stop_gradient_unrecorded)))}
    rung = out["ladder-1"]
    assert rung["verdict"] == "partly"
    assert rung["ours"]["text"].count("stop-gradient not recorded in this data file") == 2
    recorded = {c["id"]: c for c in audit.claims(write(tmp_path / "ok", paper_like()))}["ladder-1"]
    assert "not recorded" not in recorded["ours"]["text"] and recorded["verdict"] == "reproduced"


# ------------------------------------------------------------------ smoke, profiles, malformed files

def test_smoke_profile_never_yields_reproduced(tmp_path):
    smoke = paper_like()
    for obj in smoke.values():
        obj["profile"] = obj["provenance"]["profile"] = "smoke"
    cl = audit.claims(write(tmp_path / "data", smoke))
    assert {c["verdict"] for c in cl} == {audit.SMOKE}
    assert {c["rule_says"] for c in cl} == {"reproduced"}  # what the rule computed, kept apart
    assert all(c["profile"] == "smoke" for c in cl)
    assert "smoke" in audit.summary_line(cl)
    cells = [ln.rsplit("|", 2)[-2] for ln in audit.markdown(cl).splitlines() if ln.startswith("| `")]
    assert len(cells) == len(cl) and not [c for c in cells if "reproduced" in c]


def test_one_smoke_file_marks_only_its_claims_and_rungs(tmp_path):
    files = paper_like()
    files["ablations"]["profile"] = "smoke"
    v = verdicts(write(tmp_path / "data", files))
    assert v["lstm-cf-tuning"] == v["supervised-control"] == v["full-state-probe"] == audit.SMOKE
    assert v["indicator-uwm-cf"] == v["ladder-7"] == "reproduced"


def test_unknown_profile_is_no_data(tmp_path):
    files = paper_like()
    files["theorem"]["profile"] = "exploratory"
    files["theorem"]["provenance"]["profile"] = "exploratory"
    c = next(c for c in audit.claims(write(tmp_path / "data", files)) if c["id"] == "theorem")
    assert c["verdict"] == "no data" and c["rule_says"] == "reproduced" and "exploratory" in c["reason"]


def test_malformed_file_is_an_error_with_the_one_sentence_reason(tmp_path, capsys):
    """A file that exists but is refused is an error (one sentence, exit 2), never `no data`."""
    folder = write(tmp_path / "data", paper_like())
    (folder / "action_binding.json").write_text('{"experiment": "action_binding", ', encoding="utf-8")
    with pytest.raises(datafile.DataFileError) as e:
        audit.claims(folder)
    msg = str(e.value)
    assert "action_binding.json is not valid JSON" in msg and "make data-action_binding" in msg
    assert not e.value.absent and "\n" not in msg and msg.endswith(".")
    assert cli.main(["audit", "--data", str(folder)]) == 2
    out = capsys.readouterr()
    assert out.out == "" and out.err.strip().splitlines() == [msg]  # nothing printed but the sentence


def test_an_absent_file_is_no_data_but_an_absent_experiment_too(tmp_path):
    """`no data` is kept for what was never produced: a file, or an experiment's rows in one."""
    files = paper_like()
    del files["action_binding"]
    files["ablations"]["full_state"] = [r for r in files["ablations"]["full_state"] if r["model"] == "uwm_cf"]
    cl = {c["id"]: c for c in audit.claims(write(tmp_path / "data", files))}
    assert cl["indicator-uwm-cf"]["verdict"] == "no data"
    assert "action_binding.json is missing" in cl["indicator-uwm-cf"]["reason"]
    assert cl["full-state-probe"]["verdict"] == "no data" and "lstm_cf variant" in cl["full-state-probe"]["reason"]
    assert cl["delta-r2"]["verdict"] == "reproduced"


def test_extra_protocols_never_crash(tmp_path):
    files = paper_like()
    for s in S3:
        files["action_binding"]["rows"].append({"model": "uwm", "protocol": "teacher_online_future", "seed": s,
                                                "h1_h0_ratio": 0.02, "commutator_ratio": 0.5})
        files["action_binding"]["rows"].append({"model": "uwm", "protocol": "replay", "seed": s,
                                                "h1_h0_ratio": 5.0, "commutator_ratio": 0.5})
    cl = {c["id"]: c for c in audit.claims(write(tmp_path / "data", files))}
    assert cl["teacher-forced-inert"]["verdict"] == "reproduced"
    assert "replay" in cl["teacher-forced-inert"]["reason"]
    assert "teacher_online_future" in cl["teacher-forced-inert"]["ours"]["text"]
    assert cl["retrieval"]["verdict"] == "reproduced"


def _drop_battery(f):
    del f["action_binding"]["battery"]


def _drop_one_retrieval(f):
    del f["blind_rollout"]["rows"][0]["retrieval"]


def _protocol_on_one_seed(f):
    f["action_binding"]["rows"].append({"model": "uwm", "protocol": "replay", "seed": 42, "h1_h0_ratio": 5.0,
                                        "commutator_ratio": 0.5})


def _full_state_not_a_list(f):
    f["ablations"]["full_state"] = "not a list"


def _impossible_accuracy(f):
    f["action_binding"]["indicator"][0]["conditions"]["correct"]["accuracy"] = 1.7


def _majority_unrecorded(f):  # optional keys, absent on every seed alike: the rule needs one of them
    for r in f["action_binding"]["indicator"]:
        r.pop("majority_accuracy")
        r.pop("class_counts")


def _no_reduced_purity(f):
    for r in f["invariants"]["rows"]:
        del r["per_step"]["reduced_purity"]


def _theorem_without_s2(f):
    for r in f["theorem"]["rows"]:
        del r["s2_numerical_min"]


@pytest.mark.parametrize("break_it, claim, reason", [
    (_drop_battery, "action-controls", "action_binding.json lacks the required key `battery`"),
    (_drop_one_retrieval, "retrieval", "blind_rollout.json lacks `rows[0].retrieval`, which the other seeds"),
    (_protocol_on_one_seed, "teacher-forced-inert", "has no `rows` row for uwm replay with seed 123"),
    (_full_state_not_a_list, "full-state-probe", "has the string 'not a list' at `full_state` where a list"),
    (_impossible_accuracy, "indicator-uwm-cf", "has 1.7 at `indicator[0].conditions.correct.accuracy`, outside [0, 1]"),
    (_majority_unrecorded, "indicator-uwm-cf", "the rule of claim `indicator-uwm-cf` cannot judge it "
                                               "(action_binding.json indicator rows have no majority_accuracy"),
    (_no_reduced_purity, "reduced-state", "the rule of claim `reduced-state` cannot judge it "
                                          "(invariants.json rows have no `per_step.reduced_purity`)"),
    (_theorem_without_s2, "theorem", "the rule of claim `theorem` cannot judge it (theorem.json rows lack one of"),
], ids=lambda x: x.__name__.strip("_") if callable(x) else "")
def test_incomplete_or_impossible_files_are_errors_never_no_data(tmp_path, break_it, claim, reason):
    """Before schemas, the rules averaged whatever rows had the key; then the file was refused
    as `no data`. A file that exists is judged or refused with its sentence: never `no data`."""
    folder = write(tmp_path / "data", _mutate(paper_like(), break_it))
    with pytest.raises(datafile.DataFileError) as e:
        audit.claims(folder, ids=[claim])
    msg = str(e.value)
    assert reason in msg and "\n" not in msg and msg.endswith(".") and not e.value.absent, msg


_RULE_CLAIMS = [cid for cid in audit.ORDERED if audit.REGISTRY[cid].rule is not None]
_EVIDENCE_CLAIMS = [cid for cid in audit.ORDERED if audit.REGISTRY[cid].evidence]


@pytest.mark.parametrize("cid", _EVIDENCE_CLAIMS)
def test_each_claim_absent_file_is_no_data_corrupt_file_is_an_error(tmp_path, cid):
    c = audit.REGISTRY[cid]
    files = paper_like()
    assert set(c.evidence) <= set(files), f"paper_like() lacks evidence of {cid}"
    first = c.evidence[0]
    absent = {k: v for k, v in files.items() if k != first}
    got = {x["id"]: x for x in audit.claims(write(tmp_path / "absent", absent), ids=[cid])}[cid]
    assert got["verdict"] == "no data" and f"{first}.json is missing" in got["reason"], got["reason"]

    folder = write(tmp_path / "corrupt", files)
    (folder / f"{first}.json").write_text(json.dumps(files[first])[:-40], encoding="utf-8")
    with pytest.raises(datafile.DataFileError, match=rf"{first}\.json is not valid JSON"):
        audit.claims(folder, ids=[cid])


@pytest.mark.parametrize("cid", _RULE_CLAIMS)
def test_each_rule_stopped_by_its_data_is_an_error(tmp_path, monkeypatch, paper_dir, cid):
    """Whatever stops a rule on files that exist (here a TypeError) is an error naming the
    claim, not `no data`; only `Missing` (an experiment never run) is `no data`."""
    c = audit.REGISTRY[cid]

    def broken(D, P):
        raise TypeError("unsupported operand type(s) for -: 'str' and 'float'")

    def absent(D, P):
        raise audit.Missing("no rows of model xyz")

    monkeypatch.setitem(audit.REGISTRY, cid, dataclasses.replace(c, rule=broken))
    with pytest.raises(rules.AuditError) as e:
        audit.claims(paper_dir, ids=[cid])
    msg = str(e.value)
    assert f"the rule of claim `{cid}` cannot judge" in msg and "TypeError: unsupported operand" in msg, msg
    assert "\n" not in msg and msg.endswith(".")
    monkeypatch.setitem(audit.REGISTRY, cid, dataclasses.replace(c, rule=absent))
    got = {x["id"]: x for x in audit.claims(paper_dir, ids=[cid])}[cid]
    assert got["verdict"] == "no data" and "no rows of model xyz" in got["reason"]


# ------------------------------------------------------------------ strict, outputs, README

def test_strict_exit_codes(tmp_path, paper_dir, capsys):
    broken = write(tmp_path / "broken", _mutate(paper_like(), _lstm_k1_below_uwm))
    assert audit.main(data_dir=paper_dir, strict=True) == 0
    assert audit.main(data_dir=broken, strict=True) == 1
    assert audit.main(data_dir=broken) == 0  # the plain command always exits 0
    assert audit.main(data_dir=tmp_path / "empty", strict=True) == 0  # no data is not a failure
    assert cli.main(["audit", "--data", str(broken), "--strict"]) == 1  # the CLI's call matches main()
    assert cli.main(["audit", "--data", str(broken), "--json"]) == 0
    out = capsys.readouterr().out
    assert json.loads(out[out.index("[\n"):])[0]["id"] == "ladder-1"


def test_claims_json_and_md(tmp_path, paper_claims):
    md, js = audit.write_outputs(paper_claims, tmp_path / "figs")
    objs = json.loads(js.read_text(encoding="utf-8"))
    assert isinstance(objs, list) and [o["id"] for o in objs][:8] == FIXED_IDS[:8]
    assert set(FIXED_IDS) <= {o["id"] for o in objs}
    assert all(all(k in o for k in REQUIRED_FIELDS) for o in objs)
    text = md.read_text(encoding="utf-8")
    assert text == audit.results_markdown(paper_claims)
    assert ("| id | claim | paper | ours | rule | verdict (paper's 3 seeds) | verdict (all 3 seeds) | stability | "
            "holds in | 95 % interval vs paper |") in text
    assert "**Verdict stability**" in text
    assert all(all(k in o for k in STABILITY_FIELDS) for o in objs)
    assert "no result file backs it" in text  # the missing-evidence ledger
    assert not [p for p in tmp_path.joinpath("figs").iterdir() if p.name.startswith(".")]  # no temp files left


README = """# title

intro 0.5 words
<!-- results:start -->
old generated text
<!-- results:end -->

## after
tail text
"""


def test_update_readme_rewrites_only_between_the_markers(tmp_path, paper_claims):
    readme = tmp_path / "README.md"
    readme.write_text(README, encoding="utf-8")
    audit.update_readme(paper_claims, readme)
    new = readme.read_text(encoding="utf-8")
    start, end = audit.MARKERS
    assert new.split(start)[0] == README.split(start)[0]
    assert new.split(end)[1] == README.split(end)[1]
    inside = new.split(start)[1].split(end)[0]
    assert "old generated text" not in inside and audit.results_markdown(paper_claims, rules=False) in inside
    # compact: the rules live in figures/claims.md and notebook 10, not in the README
    assert "| rule |" not in inside and "figures/claims.md" in inside
    assert all(c["rule"] not in inside for c in paper_claims if len(c["rule"]) > 40)
    assert "| rule |" in audit.results_markdown(paper_claims)
    audit.update_readme(paper_claims, readme)
    assert readme.read_text(encoding="utf-8") == new  # idempotent


def test_update_readme_refuses_bad_markers_and_smoke(tmp_path, paper_claims):
    readme = tmp_path / "README.md"
    readme.write_text("# no markers\n", encoding="utf-8")
    with pytest.raises(ValueError, match="results:start"):
        audit.update_readme(paper_claims, readme)
    assert readme.read_text(encoding="utf-8") == "# no markers\n"
    readme.write_text(README, encoding="utf-8")
    smoke = [dict(c, profile="smoke") for c in paper_claims]
    with pytest.raises(ValueError, match="smoke"):
        audit.update_readme(smoke, readme)
    assert readme.read_text(encoding="utf-8") == README


def test_section_for_each_experiment_notebook(paper_dir):
    assert set(audit.NOTEBOOK_CLAIMS) == {"00_theorem_check", "01_invariants", "02_collapse", "03_context_probe",
                                          "04_blind_rollout", "05_action_binding", "06_ablations",
                                          "08_predictors", "09_belief", "12_testbeds"}
    numbered = {i for ids in audit.NOTEBOOK_CLAIMS.values() for i in ids}
    assert numbered == set(audit.NUMBER_CLAIMS)
    text = audit.section("05_action_binding", paper_dir)
    assert "`indicator-uwm-cf`" in text and "`delta-r2`" not in text
    with pytest.raises(ValueError):
        audit.section("99_nope", paper_dir)


def test_is_committed():
    assert audit.is_committed(paths.DATA) and audit.is_committed(paths.NOTEBOOKS / ".." / "data")
    assert not audit.is_committed(paths.ROOT / "build" / "smoke" / "data")


# ------------------------------------------------------------------ the paper's numbers

def test_paper_numbers_come_from_the_committed_file(tmp_path, paper_dir):
    """A paper_reported.json in the audited folder is ignored: the committed one is read."""
    fake = json.loads((paths.DATA / "paper_reported.json").read_text(encoding="utf-8"))
    for r in fake["rows"]:
        if r["id"] == "indicator.uwm_cf.correct":
            r["text"] = "9.999"
    (paper_dir / "paper_reported.json").write_text(json.dumps(fake), encoding="utf-8")
    try:
        c = next(c for c in audit.claims(paper_dir) if c["id"] == "indicator-uwm-cf")
        assert "9.999" not in c["paper"]["text"] and "0.770" in c["paper"]["text"]
    finally:
        (paper_dir / "paper_reported.json").unlink()


def test_paper_reported_is_a_valid_data_file():
    from uwm import datafile

    obj = datafile.load("paper_reported", paths.DATA)
    assert isinstance(obj["provenance"], dict) and "uwm-jepa.tex" in obj["provenance"]["source"]
    ids = [r["id"] for r in obj["rows"]]
    assert len(ids) == len(set(ids))
    for r in obj["rows"]:
        assert r["quantity"] and r["where"] and r["text"], r["id"]
        assert any(k in r for k in ("value", "mean", "range")), r["id"]
    for claim in audit.REGISTRY.values():  # every paper id a claim quotes exists
        assert all(pid in ids for _, pid in claim.paper), claim.id
    assert not re.search(r"(?<![\w.])/(?:home|tmp|work|root|Users)/|[A-Z]:\\\\", json.dumps(obj))  # no machine paths


def _paper_results():
    obj = json.loads((paths.DATA / "paper_reported.json").read_text(encoding="utf-8"))
    out = set()
    for r in obj["rows"]:
        if r.get("kind") in ("result", "bound", "range"):
            for k in ("value", "mean", "range"):  # stds (0.001, 0.010, ...) are not claims
                for v in (r[k] if isinstance(r.get(k), list) else [r.get(k)]):
                    if isinstance(v, float) and not v.is_integer():
                        out.add(abs(v))
    return out


OURS_EXPERIMENTS = ("predictors", "belief", "testbeds")
OURS_CONVENTIONS = {0.1: "the 'not decodable' R² bound and the per-third calibration tolerance of our "
                         "belief claims (docs/protocol.md §10); equal to a paper number by coincidence"}
"""Bounds of our own claims that happen to equal a number of the paper. Our claims compare with
no paper value (their `paper` cell is a note), so only these exact values are let through, and
only in our claims' files."""
AUDIT_FILES = sorted([*(paths.ROOT / "uwm" / "audit").glob("*.py"),
                      *(paths.ROOT / "uwm" / "experiments").glob("*/claims.py")])


@pytest.mark.parametrize("path", AUDIT_FILES, ids=lambda p: str(p.relative_to(paths.ROOT)))
def test_audit_module_types_none_of_the_papers_numbers(path):
    """Every literal number of the audit and of the claims' rules (code, docstrings, strings) is a
    convention, never a result of the paper: those are read from data/paper_reported.json."""
    assert len(AUDIT_FILES) >= 10  # the rules, the audit package and every experiment's claims
    results = _paper_results()
    src = path.read_text(encoding="utf-8")
    literals = set()
    with open(path, "rb") as f:
        for tok in tokenize.tokenize(f.readline):
            if tok.type == tokenize.NUMBER:
                literals.add(abs(float(tok.string)))
    literals |= {float(x) for x in re.findall(r"(?<![\w.])\d+\.\d+(?:e-?\d+)?", src)}
    hits = {x for x in literals if any(abs(x - p) <= 1e-12 * max(1.0, p) for p in results)}
    if path.parent.name in OURS_EXPERIMENTS or path.name == "rules_ours.py":
        hits -= set(OURS_CONVENTIONS)  # our claims quote no paper value; these bounds are ours
    assert not hits, f"paper numbers typed into {path.relative_to(paths.ROOT)}: {sorted(hits)}"


def test_paper_internal_checks():
    checks = {c["check"]: c for c in audit.paper_checks()}
    welch = next(c for k, c in checks.items() if k.startswith("Welch p"))
    assert welch["consistent"] is True and "0.699" in welch["result"]  # protocol §6
    assert any(c["consistent"] is False for c in checks.values())  # the two drift bounds disagree
    assert len(audit.ledger()) >= 6


def test_cost_markdown_reads_runs_and_bench(tmp_path):
    assert "No `runs.json` here" in audit.cost_markdown(tmp_path)
    runs = {"provenance": {"command": "python -m uwm run all", "git_commit": "abc1234"},
            "summary": {"runs": 3, "trained": 2, "cached": 1, "wall_time_s": 600.0, "cpu_count": 2,
                        "training_wall_time_s": 540.0, "training_time_s_summed": 1000.0,
                        "experiment_wall_time_s": {"collapse": 12.0}},
            "rows": [{"key": f"run-{i}", "wall_time_s": t} for i, t in enumerate((500.0, 300.0, 200.0))]}
    (tmp_path / "runs.json").write_text(json.dumps(runs), encoding="utf-8")
    text = audit.cost_markdown(tmp_path)
    assert "3 training runs, 2 trained and 1 found in the run cache, on a machine with 2 CPUs" in text
    assert "**10.0 min** wall" in text and "collapse 12 s" in text and "No `bench.json` here" in text


@pytest.mark.parametrize("content, fragment", [
    ("{\"summary\": ", "runs.json is not valid JSON"),
    (json.dumps({"summary": {"runs": 3, "trained": 2, "cached": 5}, "rows": []}),
     "runs.json has 2 trained and 5 cached runs in `summary`, not the 3 of `summary.runs`"),
])
def test_cost_markdown_refuses_a_broken_cost_file(tmp_path, content, fragment):
    """A cost file that exists but is broken is an error, not "No `runs.json` here"."""
    (tmp_path / "runs.json").write_text(content, encoding="utf-8")
    with pytest.raises(datafile.DataFileError, match=re.escape(fragment)):
        audit.cost_markdown(tmp_path)


# ------------------------------------------------------------------ verdicts on seed subsets

def _ten_seed_commutator(files):
    """The commutator claim on the ten reporting seeds: the paper's three at 0 (commuting), the
    other seven at 1.2 (0.6 in the authors' convention, the paper's order). All ten: mean 0.42, reproduced; a 3-seed subset is
    reproduced iff it holds at most one of the three zeros (mean ≥ 0.4 > 0.68 / √10)."""
    from uwm import experiments

    f = copy.deepcopy(files)
    ab = f["action_binding"]
    new = [s for s in experiments.REPORTING_SEEDS if s not in ab["seeds"]]
    ab["seeds"] = list(experiments.REPORTING_SEEDS)
    for key in ("rows", "indicator", "battery"):  # a valid 10-seed file: every 3-seed group on all ten
        rows = ab.get(key, [])
        for r in [r for r in rows if r["seed"] == 42]:
            group = [q for q in rows if q.get("model") == r.get("model") and q.get("protocol") == r.get("protocol")]
            if len(group) > 1:
                rows += [{**copy.deepcopy(r), "seed": s} for s in new]
    rows = [r for r in ab["rows"] if r["protocol"] != "counterfactual"]
    for s in experiments.REPORTING_SEEDS:
        rows.append({"model": "uwm", "protocol": "counterfactual", "seed": s, "h1_h0_ratio": 1.0,
                     "commutator_ratio": 0.0 if s in experiments.PAPER_SEEDS_3 else 1.2})
    ab["rows"] = rows
    return f


def test_stability_of_a_claim_is_the_share_of_subsets_with_its_verdict(tmp_path):
    import math

    cl = {c["id"]: c for c in audit.claims(write(tmp_path / "d", _ten_seed_commutator(paper_like())))}
    c = cl["commutator"]
    assert c["verdict"] == c["verdict_all_seeds"] == "reproduced" and c["n_seeds"] == 10
    assert c["verdict_paper_seeds"] == "not reproduced" and c["paper_seeds"] == [42, 123, 456]
    exact = (math.comb(7, 3) + math.comb(7, 2) * math.comb(3, 1)) / math.comb(10, 3)
    assert c["stability_subsets"] == 120 and c["stability"] == pytest.approx(exact)
    assert c["fragile"] is True and c["holds_in"] is None
    assert "**fragile**" in audit.markdown([c]) and "`commutator`" in audit.robustness_markdown([c])
    assert "verdict (paper's 3 seeds)" in audit.markdown([c]) and "verdict (all 10 seeds)" in audit.markdown([c])


def test_claims_without_seeds_to_resample_say_so(paper_claims):
    by = {c["id"]: c for c in paper_claims}
    assert by["theorem"]["stability"] is None and "1 seed" in by["theorem"]["stability_note"]
    assert by["ladder-1"]["stability"] is None and "no per-seed data" in by["ladder-1"]["stability_note"]
    three = by["commutator"]  # three seeds: one subset, the data themselves
    assert three["stability"] == 1.0 and three["stability_subsets"] == 1 and "trivial" in three["stability_note"]
    assert not any(c["fragile"] for c in paper_claims)


def test_seed_columns_read_sensibly_beside_a_one_seed_check():
    """A rung's table holding the theorem check (one generator seed, none of the paper's) and a
    ten-seed claim: headed by the ten seeds, the check noted as one seed and as judged on all
    its data, never "all 1 seeds" above a ten-seed row."""
    base = {"claim": "c", "paper": {"text": "p"}, "ours": {"text": "o"}, "rule": "r", "reason": "why",
            "profile": "paper", "verdict": "reproduced", "verdict_paper_seeds": "reproduced"}
    one = {**base, "id": "theorem", "n_seeds": 1, "paper_seeds": []}
    ten = {**base, "id": "invariants", "n_seeds": 10, "paper_seeds": [42, 123, 456]}
    md = audit.markdown([one, ten])
    head, _, row_one, row_ten = md.splitlines()[:4]
    assert "| verdict (paper's 3 seeds) | verdict (all 10 seeds) |" in head and "1 seeds" not in md
    assert "**reproduced** (on all its data: 1 seed) | **reproduced**: why (1 seed) |" in row_one
    assert "**reproduced** | **reproduced**: why |" in row_ten  # the column's own counts: no note
    alone = audit.markdown([one])
    assert "| verdict (paper's seeds) | verdict (all 1 seed) |" in alone  # no paper's seeds: no count


def test_a_rung_is_rederived_on_each_subset(tmp_path):
    files = paper_like()
    uwm = dict(zip(S5, [0.95, 0.96, 0.97, 0.88, 0.87]))  # on 42, 123, 456 alone UWM is significantly higher
    for r in files["context_probe"]["rows"]:
        if r["model"] == "uwm":
            r["probe_r2"] = uwm[r["seed"]]
    folder = write(tmp_path / "d", files)
    cl = {c["id"]: c for c in audit.claims(folder)}
    cp, rung = cl["context-probe"], cl["ladder-4"]
    assert cp["verdict"] == "reproduced" and cp["stability_subsets"] == 10 and cp["stability"] == pytest.approx(0.9)
    assert cp["paper_seeds"] == S5  # the context probe's paper seeds are five
    assert rung["stability"] == cp["stability"] and rung["n_seeds"] == 5
    P = audit.Paper.load()
    sub = audit.SeedSubsets(folder, P, {}, {})
    assert sub.verdict("context-probe", frozenset(S3)) == sub.verdict("ladder-4", frozenset(S3)) == "partly"


def test_the_all_seeds_subset_of_the_committed_data_gives_the_audit_verdict():
    cl = audit.claims(paths.DATA)
    sub = audit.SeedSubsets(paths.DATA, audit.Paper.load(), {}, {c["id"]: c for c in cl})
    for c in cl:
        u = sub.universe(c["id"])
        if c["verdict"] in (audit.NO_DATA, audit.SMOKE) or not u:
            continue
        assert sub.verdict(c["id"], frozenset(u)) == sub.verdict(c["id"]) == c["verdict"], c["id"]
        assert c["verdict_all_seeds"] == c["verdict"]


def test_comparisons_and_claims_carry_a_bootstrap_interval(paper_claims):
    by = {c["id"]: c for c in paper_claims}
    iv = by["commutator"]["interval"]
    assert iv["paper_id"] == "commutator" and iv["method"] == "BCa" and iv["n"] == 3
    assert iv["low"] <= iv["mean"] <= iv["high"] and iv["paper"] == pytest.approx(0.68)
    assert all("interval" in x for c in paper_claims for x in c.get("comparison", []))
    assert by["theorem"]["interval"] is None  # nothing measured per seed
    assert "95 % interval" in audit.rung_markdown(paper_claims, "ladder-7")


def test_holds_in_applies_each_rule_in_every_universe(tmp_path):
    """A universe that replaces action_binding by commuting generators: the commutator claim
    holds in the default universe only; a claim whose evidence the multiverse never recomputes
    (the theorem) is not mapped."""
    files = paper_like()
    sub = {k: v for k, v in copy.deepcopy(files["action_binding"]).items()
           if k not in ("experiment", "profile", "provenance")}
    for r in sub["rows"]:
        r["commutator_ratio"] = 0.0
    for r in sub["battery"]:
        r["commutator_ratio"] = 0.0
    files["multiverse"] = _file("multiverse", seeds=S3, config={}, default={"filter_tying": "none"},
                                universes=[{"label": "filter_tying=h0", "choices": {"filter_tying": "h0"},
                                            "differs": {"filter_tying": "h0"}, "data": {"action_binding": sub}}])
    cl = {c["id"]: c for c in audit.claims(write(tmp_path / "d", files))}
    h = cl["commutator"]["holds_in"]
    assert (h["reproduced"], h["tried"]) == (1, 2)
    assert [u["verdict"] for u in h["universes"]] == ["reproduced", "not reproduced"]
    assert h["universes"][1]["values"] == [0.0, 0.0, 0.0]
    assert cl["theorem"]["holds_in"] is None and cl["ladder-7"]["holds_in"]["tried"] == 2
    assert "1 of 2" in audit.markdown([cl["commutator"]])


def _regime_file(sub: dict, seeds=S3) -> dict:
    """A regime data file whose calibrated universe replaces action_binding by `sub`."""
    authors = {"purity": 0.0627, "reduced_purity": 0.1253, "objective": {"effective_rank": 13.0}}
    reading = {"k_form": "weak", "probe": "standardised"}
    return _file("regime", seeds=seeds, authors=authors, validation_seeds=[9001], committed=[],
                 rows=[{"reading": "default", "model": "uwm", "seed": seeds[0], "purity": 0.5, "reduced_purity": 0.6,
                        "distance_to_mixed": 0.66}],
                 trials=[{"number": 0, "state": "COMPLETE", "diverged": False, "reading": reading, "objective": 1.0}],
                 chosen={"trial": 0, "reading": reading, "objective": 1.0, "within_tolerance": False},
                 universe={"label": "regime=calibrated", "choices": {"filter_tying": "none", "regime": "calibrated"},
                           "default": {"filter_tying": "none", "regime": "default"},
                           "differs": {"regime": "calibrated"}, "seeds": seeds, "data": {"action_binding": sub}})


def test_the_calibrated_universe_is_judged_beside_the_default_on_its_own_seeds(tmp_path):
    """The regime experiment's universe: a row of holds_in (its label says regime, its seeds are
    its own), outside the multiverse's counts, and set beside the default on the same seeds."""
    files = paper_like()
    sub = {k: v for k, v in copy.deepcopy(files["action_binding"]).items()
           if k not in ("experiment", "profile", "provenance")}
    for r in sub["rows"] + sub["battery"]:
        r["commutator_ratio"] = 0.0
    files["multiverse"] = _file("multiverse", seeds=S3, config={}, default={"filter_tying": "none"}, universes=[])
    files["regime"] = _regime_file(sub)
    cl = {c["id"]: c for c in audit.claims(write(tmp_path / "d", files))}
    h = cl["commutator"]["holds_in"]
    assert (h["reproduced"], h["tried"]) == (1, 1)  # the multiverse's own: the default universe only
    assert [u["label"] for u in h["universes"]] == ["default", "regime=calibrated"]
    assert h["universes"][1]["seeds"] == S3 and h["universes"][1]["verdict"] == "not reproduced"
    assert h["regime"]["verdict"] == "not reproduced" and h["regime"]["default_verdict"] == "reproduced"
    assert cl["theorem"]["holds_in"] is None  # the regime's universe does not recompute the theorem
    table = audit.markdown([cl["commutator"]])
    assert "authors' regime (3 seeds)" in table and "**not reproduced** (default: reproduced)" in table
    from uwm.audit import findings
    line = findings._universes(cl["commutator"])
    assert "not reproduced in the authors'-regime reading (regime=calibrated, 3 seeds; the default there: reproduced)" in line


def test_a_regime_file_without_the_regime_in_its_universe_is_refused(tmp_path):
    files = paper_like()
    sub = {k: v for k, v in copy.deepcopy(files["action_binding"]).items()
           if k not in ("experiment", "profile", "provenance")}
    files["regime"] = _regime_file(sub)
    files["regime"]["universe"]["differs"] = {"probe": "raw_cv"}
    folder = write(tmp_path / "d", files)
    with pytest.raises(datafile.DataFileError, match="regime = calibrated"):
        datafile.load("regime", folder)


def test_our_claims_read_in_their_own_words_and_are_counted_apart():
    """ours-* claims (docs/protocol.md §10): holds / partly / does not hold, a table of their own,
    and counts apart from the paper's claims."""
    from uwm.audit.rules import NOT_REPRODUCED, PARTLY, REPRODUCED

    base = {"claim": "c", "paper": {"text": "p"}, "ours": {"text": "o"}, "rule": "r", "reason": "why",
            "n_seeds": 10, "paper_seeds": [42, 123, 456], "profile": "paper"}
    cl = [{**base, "id": "delta-r2", "verdict": REPRODUCED},
          {**base, "id": "ours-lie-blind", "verdict": REPRODUCED},
          {**base, "id": "ours-belief-std", "verdict": NOT_REPRODUCED},
          {**base, "id": "ours-orbit-floor", "verdict": PARTLY}]
    line = audit.summary_line(cl)
    assert "1 claim of the paper: 1 reproduced" in line
    assert "3 of our own: 1 holds, 1 partly, 1 does not hold" in line
    assert "2 do not hold" in audit.summary_line(cl + [dict(cl[2], id="ours-belief-mean")])
    md = audit.markdown(cl)
    paper_part, ours_part = md.split("Beyond the paper")
    assert "`delta-r2`" in paper_part and "ours-" not in paper_part
    assert "**holds**" in ours_part and "**does not hold**" in ours_part and "reproduced" not in ours_part
    pub = {c["id"]: c for c in audit.published([dict(c, verdict_all_seeds=PARTLY) for c in cl])}
    assert (pub["delta-r2"]["source"], pub["delta-r2"]["reads"]) == ("paper", REPRODUCED)
    assert (pub["ours-lie-blind"]["source"], pub["ours-lie-blind"]["reads"]) == ("ours", "holds")
    assert pub["ours-belief-std"]["reads"] == "does not hold"
    assert pub["ours-belief-std"]["reads_all_seeds"] == "partly" and "reads_paper_seeds" not in pub["delta-r2"]
    assert pub["ours-belief-std"]["verdict"] == NOT_REPRODUCED  # the rule's verdict is kept as it is


def test_each_of_our_rules_says_does_not_hold_when_the_effect_is_reversed(paper_dir, tmp_path):
    """The reverse of paper_like's effects: every one of our rules must flip (a rule that cannot
    fail is a defect)."""
    import json
    import shutil

    data = tmp_path / "data"
    shutil.copytree(paper_dir, data)
    pred = json.loads((data / "predictors.json").read_text())
    for r in pred["rows"]:
        if r["model"] in ("lie", "uwm_orbit"):  # one more point of R² lost blind: ΔR² + 1
            r["blind_r2"] = {k: v - 1.0 for k, v in r["blind_r2"].items()}
            r["delta_r2"] = {k: r["teacher_r2"][k] - b for k, b in r["blind_r2"].items()}
        if r["model"] == "uwm_orbit":
            r["spectrum_gap"] = {"5": r["spectrum_gap"]["5"] + 0.5}
    for r in pred["indicator"]:
        c = r["conditions"]
        c["none"]["accuracy"], c["wrong"]["accuracy"] = c["correct"]["accuracy"] + 0.1, c["correct"]["accuracy"] + 0.1
    (data / "predictors.json").write_text(json.dumps(pred))
    bel = json.loads((data / "belief.json").read_text())
    for r in bel["rows"]:
        if r["model"] == "uwm":
            r["mean_v_r2"]["0"] -= 0.6
            r["std_v_r2"]["0"] -= 0.78
            r["entropy_spearman_reduced"]["0"] -= 0.7
            r["coverage"]["0"]["all"] -= 0.2
    (data / "belief.json").write_text(json.dumps(bel))
    tb = json.loads((data / "testbeds.json").read_text())
    for r in tb["rows"]:
        if r["model"] == "uwm":  # more lost blind, worse context, actions of no use, no belief
            r["delta_r2"] = {k: v + 5.0 for k, v in r["delta_r2"].items()}
            r["context_r2"] -= 0.5
            c = r["indicator"]["conditions"]
            c["wrong"] = c["shuffled_batch"] = c["correct"] + 0.1
            if "belief" in r:
                r["belief"]["posterior_r2"] -= 0.6
                r["belief"]["entropy_spearman"] -= 0.7
    (data / "testbeds.json").write_text(json.dumps(tb))
    ours = audit.claims(data, ids=[i for i in audit.NUMBER_CLAIMS if i.startswith("ours-")])
    assert len(ours) == 20
    assert {c["id"]: c["verdict"] for c in ours} == {c["id"]: "not reproduced" for c in ours}


def test_regime_markdown_names_what_the_reading_explains_and_what_it_does_not():
    def claim(cid, default, regime):
        return {"id": cid, "claim": cid, "holds_in": {"regime": {"label": "regime=calibrated", "seeds": [1, 2, 3],
                                                                  "verdict": regime, "default_verdict": default}}}
    text = audit.regime_markdown([claim("a", "not reproduced", "reproduced"), claim("b", "not reproduced", "partly"),
                                  claim("c", "partly", "partly"), claim("d", "reproduced", "reproduced"),
                                  claim("e", "reproduced", "not reproduced"), {"id": "f", "claim": "f", "holds_in": None}])
    lines = {ln.split(":")[0][2:]: ln.split(": ")[-1] for ln in text.splitlines() if ln.startswith("- ")}
    assert lines["not reproduced in full by default, reproduced in the authors'-regime reading (the regime explains them)"] == "`a`"
    assert lines["not reproduced in full in either, closer in that reading"] == "`b`"
    assert lines["not reproduced in full in either, no closer (the regime does not explain them)"] == "`c`"
    assert lines["reproduced in both"] == "`d`" and lines["reproduced by default only"] == "`e`"
    assert "`f`" not in text and "3 seeds" in text
    assert "absent" in audit.regime_markdown([{"id": "f", "claim": "f", "holds_in": None}])


def test_the_multiverse_view_leaves_the_regime_universe_out():
    from uwm.experiments.multiverse import plots as mv_plots
    c = {"id": "x", "holds_in": {"reproduced": 1, "tried": 1, "seeds": S3, "regime": {"verdict": "partly"},
                                 "universes": [{"label": "default", "choices": {"filter_tying": "none"}},
                                               {"label": "regime=calibrated", "choices": {"regime": "calibrated"}}]}}
    only = {"id": "y", "holds_in": {"reproduced": 0, "tried": 0, "seeds": S3, "regime": {"verdict": "partly"},
                                    "universes": [{"label": "regime=calibrated", "choices": {"regime": "calibrated"}}]}}
    view = mv_plots.multiverse_view([c, only, {"id": "z", "holds_in": None}])
    assert [u["label"] for u in view[0]["holds_in"]["universes"]] == ["default"] and "regime" not in view[0]["holds_in"]
    assert view[1]["holds_in"] is None and view[2]["holds_in"] is None
    assert len(c["holds_in"]["universes"]) == 2  # the claims themselves are left alone
