"""The regime experiment's pieces: the weak-measurement K(o), the fingerprints, the objective and
the README's findings block."""
import math

import numpy as np
import pytest
import torch

from uwm import density as dm
from uwm import ensemble as E
from uwm import fingerprints as fp
from uwm import runs
from uwm import train as T
from uwm.audit import findings
from uwm.env import EnvConfig
from uwm.experiments import regime  # noqa: F401  (the folder imports nothing)
from uwm.experiments.regime import compute as R
from uwm.experiments.regime import plots as RP
from uwm.model import UWMConfig, UWMJEPA, measurement_generators


@pytest.mark.parametrize("scale", [1e-3, 1.0, 1e3])
def test_weak_measurement_is_bounded_whatever_the_parameters(scale):
    A = dm.random_hermitian((5,), 8, scale=scale, dtype=torch.complex128)
    cfg = UWMConfig(k_form="weak", k_strength=0.3)
    G = measurement_generators(A, cfg)
    assert float(torch.linalg.matrix_norm(G).max()) < 0.3  # ‖log K‖_F < κ
    K = dm.expm_hermitian(G, shift=True)
    lam = torch.linalg.eigvalsh(K)
    assert float(lam.min()) > math.exp(-2 * 0.3) - 1e-9  # spectrum within [e^{−2κ}, 1]
    assert torch.allclose(lam.max(-1).values, torch.ones(5, dtype=lam.dtype), atol=1e-12)
    assert torch.equal(measurement_generators(A, UWMConfig()), A)  # exp: the generator itself
    with pytest.raises(ValueError, match="k_form"):
        measurement_generators(A, UWMConfig(k_form="strong"))


def test_weak_ensemble_member_equals_the_run_trained_alone():
    cfgs = [T.TrainConfig(model="uwm", target="passive", steps=6, log_every=2, seed=s,
                          uwm=UWMConfig(k_form="weak", k_strength=0.5, k_init_scale=0.01)) for s in (42, 7)]
    (m_ens, r_ens), _ = E.train_ensemble(cfgs)
    m_alone, r_alone = T.train(cfgs[0], quiet=True)
    # the same operations in the same order as the lone model: the same bits on one machine
    assert r_ens["loss_curve"] == r_alone["loss_curve"]
    sa, sb = m_ens.state_dict(), m_alone.state_dict()
    assert all(torch.equal(sa[k], sb[k]) for k in sa)


def test_ensemble_and_model_use_the_same_weak_operators():
    cfg = UWMConfig(k_form="weak", k_strength=0.2)
    model = UWMJEPA(cfg, EnvConfig())
    K_model = model.encoder.measurement_ops()
    K_step = model.step_operators()["encoder"][0]
    assert torch.allclose(K_model, K_step, atol=1e-6)
    exp_model = UWMJEPA(UWMConfig(), EnvConfig())
    exp_model.load_state_dict(model.state_dict())
    assert not torch.allclose(exp_model.encoder.measurement_ops(), K_model, atol=1e-3)  # the form matters


def test_state_fingerprints_of_a_model():
    torch.manual_seed(0)
    model = UWMJEPA(UWMConfig(k_init_scale=0.3), EnvConfig()).eval()
    out = fp.states(model, EnvConfig(), passive=False, n=16)
    assert 1 / 16 <= out["purity"] <= 1 and 1 / 8 <= out["reduced_purity"] <= 1
    assert 0 <= out["entropy"] <= math.log(16) + 1e-9
    assert out["hs_from_start"][0] == 0.0 and len(out["hs_from_start"]) == fp.ROLLOUT_STEPS + 1
    rel = np.array(out["hs_from_start_relative"]) * out["distance_to_mixed"]
    assert np.allclose(rel, out["hs_from_start"])
    # ‖ρ − I/16‖² = tr ρ² − 1/16 for each state, so the mean distance is at most √(mean purity − 1/16)
    assert out["distance_to_mixed"] <= math.sqrt(out["purity"] - 1 / 16) + 1e-9


def test_commutator_in_both_conventions():
    torch.manual_seed(1)
    model = UWMJEPA(UWMConfig(), EnvConfig())
    g = fp.generators(model)
    with torch.no_grad():
        ref = float(dm.commutator_ratio(model.predictor.H0(), model.predictor.H1()))
    assert g["commutator_ratio"] == pytest.approx(ref, rel=1e-5)
    assert g["commutator_ratio_authors"] == pytest.approx(ref / 2, rel=1e-5)


def test_authors_fingerprints_from_their_files():
    a = R.authors_fingerprints()
    for s in a["per_seed"]:  # the inferred convention: comm_relative = ‖[H0,H1]‖ / (2‖H0‖‖H1‖)
        assert s["commutator_ratio_authors"] == pytest.approx(s["commutator_ratio"] / 2, abs=5e-6)
    assert 1 / 16 < a["purity"] < 0.0627 and 1 / 8 < a["reduced_purity"] < 0.1253
    assert a["objective"]["hs30_relative"] == pytest.approx(a["hs_from_start"][30] / math.sqrt(a["purity"] - 1 / 16))


def test_objective_is_zero_on_the_authors_and_counts_a_factor_two():
    a = R.authors_fingerprints()["objective"]
    d = R.distance(a, a, 1 / 500)
    assert d["objective"] == 0.0 and d["within_tolerance"]
    off = {**a, "effective_rank": a["effective_rank"] * 2.1}
    d = R.distance(off, a, 1 / 500)
    assert not d["within_tolerance"] and d["log_ratio"]["effective_rank"] == pytest.approx(math.log(2.1))
    inside = {**a, "effective_rank": a["effective_rank"] / 1.9}
    assert R.distance(inside, a, 1 / 500)["within_tolerance"]
    floored = {**a, "retrieval_no_predictor_k1": 0.0}  # floored at chance, not log(0)
    assert math.isfinite(R.distance(floored, a, 1 / 500)["objective"])


def test_the_objective_reads_no_claim_statistic():
    claims_stats = {"delta_r2", "blind_r2", "indicator", "accuracy", "probe_r2", "hs_distance", "h1_h0_ratio",
                    "commutator_ratio"}
    assert not set(R.OBJECTIVE_FINGERPRINTS) & claims_stats
    assert set(R.FLOORS) == set(R.OBJECTIVE_FINGERPRINTS)


def test_committed_fingerprints_read_every_universe():
    rows = R.committed_fingerprints("data")
    universes = {r["universe"] for r in rows}
    import json
    mv = json.load(open("data/multiverse.json"))
    assert {u["label"] for u in mv["universes"]} <= universes and "default" in universes
    inv = [r for r in rows if r["source"] == "invariants"]
    assert inv and all(1 / 16 <= r["purity"] <= 1 for r in inv)


def test_findings_block_says_each_rung_once():
    claims = [{"id": "ladder-1", "kind": "rung", "claim": "A rung", "verdict": "partly", "stability": 0.5,
               "fragile": True, "holds_in": {"reproduced": 1, "tried": 3, "seeds": [1, 2, 3],
                                             "universes": [{"label": "default", "verdict": "partly"},
                                                           {"label": "obs_phase=2", "verdict": "reproduced"},
                                                           {"label": "probe=raw_cv", "verdict": "partly"}]}},
              {"id": "x", "kind": "number", "claim": "not a rung", "verdict": "reproduced"}]
    text = findings.findings_markdown(claims, None)
    assert text.count("**A rung**") == 1 and "not a rung" not in text
    assert "partly in the default universe" in text and "50 % of seed subsets (fragile)" in text
    assert "reproduced in 1 of 3 universes" in text and "obs_phase=2" in text and "probe=raw_cv" not in text
    assert "regime.json`, the regime experiment's data file, is absent" in text


def test_regime_figure_puts_the_authors_at_zero():
    a = R.authors_fingerprints()
    row = {"reading": "default", "model": "uwm", "seed": 1, **{k: v for k, v in a.items() if k != "objective"}}
    data = {"authors": a, "rows": [row, {**row, "model": "uwm_cf"}], "committed": []}
    ratios = RP.log10_ratios(data, data["rows"])
    assert ratios and all(abs(v) < 1e-12 for v in ratios.values())


@pytest.mark.parametrize("error", [T.TrainingDiverged("the loss became nan"),
                                   ValueError("Out of range float values are not JSON compliant: nan")])
def test_a_run_that_diverges_is_recorded_as_such_and_the_others_are_kept(monkeypatch, error):
    """A trial's diverged run becomes None (the trial is recorded as diverged); its other runs are
    kept; an unrelated error is raised, never taken for a divergence."""
    cfgs = [T.TrainConfig(seed=s) for s in (1, 2)]

    def fake(self, cs):
        if len(cs) > 1 or cs[0].seed == 2:
            raise error
        return [("model", {"seed": cs[0].seed})]

    monkeypatch.setattr(runs.Runner, "train_many", fake)
    assert R._train(cfgs, runs.Runner(jobs=2)) == [("model", {"seed": 1}), None]
    monkeypatch.setattr(runs.Runner, "train_many", lambda self, cs: (_ for _ in ()).throw(ValueError("bad input")))
    with pytest.raises(ValueError, match="bad input"):
        R._train(cfgs, runs.Runner(jobs=2))


def test_findings_name_the_closest_reading_and_the_fingerprints_no_reading_moves():
    fps = ["purity_excess", "effective_rank"]
    trials = [{"number": 0, "diverged": False, "objective": 3.0, "log_ratio": {"purity_excess": 5.0, "effective_rank": 1.0}},
              {"number": 1, "diverged": False, "objective": 1.0, "log_ratio": {"purity_excess": 1.5, "effective_rank": 0.5}},
              {"number": 2, "diverged": True}]
    regime = {"config": {"objective_fingerprints": fps}, "trials": trials,
              "chosen": {"trial": 1, "objective": 1.0, "within_tolerance": False, "default_objective": 3.0}}
    text = findings.regime_sentence(regime)
    assert "by any of 3 tried readings; the closest, trial 1, has mean |log ratio| 1" in text
    assert "no tried reading brings `purity_excess` within a factor 2" in text and "`effective_rank`" not in text
    assert "not evaluated yet: the data file has no calibrated universe" in text
    assert "column \"authors' regime\"" in findings.regime_sentence({**regime, "universe": {}})


def test_the_plan_reads_a_finished_study_of_this_code_and_sets_its_diverged_runs_apart(monkeypatch, smoke_validation):
    """`uwm plan` of the regime: with this code's finished study in the run cache, the study's
    runs (whatever data file lies beside it, perhaps another code version's), the diverged
    trial's runs counted apart; with no study, none is made."""
    import optuna

    from uwm import experiments as ex
    from uwm.profiles import get_profile

    data, cache = smoke_validation
    monkeypatch.setenv("UWM_RUNS", str(cache))
    prof = get_profile("smoke")
    universe = ex.universe_for("regime", prof, data)
    assert R.study_configs(prof, universe) is None and not ex.study_file("regime").exists()
    study, _ = ex.optuna_study("regime", prof.name, "minimize")
    assert R.study_configs(prof, universe) is None  # no finished trial yet
    first = R.suggest(optuna.trial.FixedTrial(R.FIRST_TRIAL))
    other = R.suggest(optuna.trial.FixedTrial({**R.FIRST_TRIAL, "lr": 1e-3}))
    for reading, diverged in ((first, False), (other, True)):
        t = study.ask()
        study._storage.set_trial_user_attr(t._trial_id, "reading", reading)
        study._storage.set_trial_user_attr(t._trial_id, "result", {"diverged": diverged, "objective": 1.0})
        if diverged:
            study.tell(t, state=optuna.trial.TrialState.FAIL)
        else:
            study.tell(t, 1.0)
    cfgs, div = R.study_configs(prof, universe)
    seeds = R._validation_seeds(prof)
    assert div == [R.config(prof, universe, other, "passive", s) for s in seeds]
    assert set(div) < set(cfgs) and R.config(prof, universe, first, "passive", seeds[0]) in cfgs
    assert R.config(prof, universe, first, "counterfactual", prof.seeds[0]) in cfgs  # the calibrated reading: trial 0
    row = ex.plan(["regime"], "smoke", data_dir=data)["rows"][0]
    assert (row["runs"], row["diverged"]) == (len(set(cfgs) - set(div)), len(div))
