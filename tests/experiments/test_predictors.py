"""Experiment `predictors`: its runs are the parameter-matched models it says, and share
notebooks 04 and 05's UWM-JEPA runs (one training, two uses)."""
from __future__ import annotations

from uwm import experiments as ex
from uwm import train
from uwm.baselines import parameter_counts
from uwm.experiments.action_binding import compute as action_binding
from uwm.experiments.blind_rollout import compute as blind_rollout
from uwm.experiments.predictors import compute


def test_configs_are_matched_and_share_the_uwm_runs_of_04_and_05():
    prof = ex.get_profile("smoke")
    u = ex.protocols.Universe()  # an explicit universe: no validation run needed
    plan = compute.by_model(prof, [42], u)
    uwm = train.build_model(plan["uwm", "passive"][0])
    n_uwm = parameter_counts(uwm)["total"]
    for (m, target), (cfg,) in plan.items():
        n = parameter_counts(train.build_model(cfg))["total"]
        assert abs(n / n_uwm - 1) <= 0.15, (m, target, n, n_uwm)
        if not m.startswith("uwm"):
            assert cfg.vector.predictor == compute.VECTOR[m] and cfg.vector.mlp_hidden == 12
    assert plan["uwm", "passive"][0] == blind_rollout.config(prof, u, "uwm", 42)
    assert plan["uwm", "counterfactual"][0] == action_binding.uwm_config(prof, u, "counterfactual", 42)
    assert plan["uwm_orbit", "passive"][0].target_projection == "orbit"
    assert plan["uwm", "passive"][0].target_projection == "none"
