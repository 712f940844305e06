"""Implementation checks made on trained models, recorded for the audit (`uwm.evaluate`)."""
from __future__ import annotations

from uwm import evaluate
from uwm.train import TrainConfig, build_model


def test_stop_gradient_check_passes_on_uwm_jepa():
    cfg = TrainConfig(model="uwm", target="teacher")
    check = evaluate.stop_gradient_check([build_model(cfg), build_model(cfg)], cfg.env)
    assert check["ok"] is True and check["n_models"] == 2
    assert "target encoder frozen" in check["text"]


def test_stop_gradient_check_fails_when_the_target_branch_takes_a_gradient():
    cfg = TrainConfig(model="uwm", target="teacher")
    leaky = build_model(cfg)
    leaky.target_encoder.requires_grad_(True)  # an EMA target that the optimiser could reach
    check = evaluate.stop_gradient_check([build_model(cfg), leaky], cfg.env)
    assert check["ok"] is False and "1 of 2" in check["text"]


def test_stop_gradient_check_of_no_model_is_not_a_pass():
    assert evaluate.stop_gradient_check([], TrainConfig().env)["ok"] is False
