"""The regime fingerprints' pieces: the weak-measurement K(o), the fingerprints and the README's
findings block (the regime experiment itself is not registered yet, protocol §11)."""
import math

import numpy as np
import pytest
import torch

from uwm import density as dm
from uwm import ensemble as E
from uwm import fingerprints as fp
from uwm import train as T
from uwm.audit import findings
from uwm.env import EnvConfig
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
