"""The vector JEPAs' predictors (uwm.baselines): each against its defining property or a
reference computation, and the parameter match of notebook 08."""
from dataclasses import replace

import numpy as np
import pytest
import torch
from scipy.integrate import solve_ivp
from scipy.linalg import expm

from uwm import train as T
from uwm.baselines import (PREDICTORS, DiagonalSSM, LiePredictor, ODEPredictor,
                           TransformerPredictor, VectorConfig, VectorJEPA, parameter_counts)
from uwm.env import ACTIONS, EnvConfig


def _model(predictor, **kw):
    torch.manual_seed(0)
    return VectorJEPA(VectorConfig(predictor=predictor, mlp_hidden=12, **kw), EnvConfig())


def test_lie_rotations_are_the_matrix_exponential_of_skew_generators():
    torch.manual_seed(1)
    lie = LiePredictor(6, init_scale=1.0)
    R = lie.operators().double().detach().numpy()
    A0, A1 = (lie.skew(w).double().detach().numpy() for w in (lie.A0, lie.A1))
    assert np.allclose(A0, -A0.T) and np.abs(A0).max() > 0.01
    for i, a in enumerate(ACTIONS):
        np.testing.assert_allclose(R[i], expm(A0 + a * A1), atol=1e-5)
        np.testing.assert_allclose(R[i] @ R[i].T, np.eye(6), atol=1e-5)


def test_lie_rollout_preserves_the_norm_and_h1_scale_removes_the_action():
    m = _model("lie")
    z = torch.randn(16, 12)
    a = torch.randint(0, 5, (16, 20))
    steps = m.predict_steps(z, a)
    for s in steps:
        torch.testing.assert_close(s.norm(dim=-1), z.norm(dim=-1), rtol=1e-4, atol=1e-4)
    other = torch.randint(0, 5, (16, 20))
    assert not torch.allclose(m.predict(z, a), m.predict(z, other))
    torch.testing.assert_close(m.predict(z, a, h1_scale=0.0), m.predict(z, other, h1_scale=0.0))
    assert m.action_ratio() > 0


def test_ssm_modes_contract_and_match_complex_arithmetic():
    torch.manual_seed(2)
    ssm = DiagonalSSM(8, 2)
    z, e = torch.randn(5, 8), torch.randn(5, 2)
    lam = torch.exp(-torch.exp(ssm.nu) + 1j * ssm.theta)
    assert (lam.abs() < 1).all()
    c = torch.complex(z[:, :4], z[:, 4:])
    ref = lam * c + torch.complex(*ssm.B(e).split(4, -1))
    out = ssm(z, e)
    torch.testing.assert_close(torch.complex(out[:, :4], out[:, 4:]), ref, rtol=1e-5, atol=1e-5)
    with torch.no_grad():
        ssm.B.weight.zero_(), ssm.B.bias.zero_()
    assert (ssm(z, e).norm(dim=-1) < z.norm(dim=-1)).all()


def test_ode_step_matches_an_accurate_reference_solution():
    torch.manual_seed(3)
    ode = ODEPredictor(4, 2, 8, steps=8, norm="none", act="gelu").double()
    z, e = torch.randn(1, 4, dtype=torch.float64), torch.randn(1, 2, dtype=torch.float64)

    def f(_, y):
        with torch.no_grad():
            return ode.f(torch.cat([torch.from_numpy(y)[None], e], -1))[0].numpy()

    ref = solve_ivp(f, (0, 1), z[0].numpy(), rtol=1e-10, atol=1e-12).y[:, -1]
    np.testing.assert_allclose(ode(z, e)[0].detach().numpy(), ref, atol=1e-6)
    assert np.abs(ref - z[0].numpy()).max() > 1e-2  # the step moves the state


def test_transformer_is_causal_and_reads_the_action_order():
    m = _model("transformer")
    z = torch.randn(4, 12)
    a = torch.randint(0, 5, (4, 6))
    b = a.clone()
    b[:, 3] = (b[:, 3] + 1) % 5
    pa, pb = m.predict_steps(z, a), m.predict_steps(z, b)
    for j in range(3):  # predictions before the changed action do not see it
        torch.testing.assert_close(pa[j], pb[j])
    assert not torch.allclose(pa[3], pb[3])
    swapped = a.clone()
    swapped[:, [0, 1]] = a[:, [1, 0]]
    same = (a[:, 0] == a[:, 1])
    assert not torch.allclose(m.predict_steps(z, swapped)[1][~same], pa[1][~same])
    assert len(pa) == 6 and torch.equal(m.predict(z, a), pa[-1])


@pytest.mark.parametrize("predictor", PREDICTORS)
def test_every_predictor_trains_and_keeps_the_interface(predictor):
    cfg = T.TrainConfig(model="lstm", steps=3, vector=replace(VectorConfig(), predictor=predictor,
                                                              mlp_hidden=12))
    model, rec = T.train(cfg, quiet=True)
    z = torch.randn(3, 12)
    a = torch.randint(0, 5, (3, 4))
    assert torch.equal(model.predict(z, a[:, :0]), z)
    assert model.predict_steps(z, a)[-1].shape == (3, 12)
    assert np.isfinite(rec["final_loss"])


@pytest.mark.parametrize("predictor", ["lie", "transformer", "ssm", "ode"])
def test_new_predictors_are_matched_to_uwm_within_15_percent(predictor):
    uwm = parameter_counts(T.build_model(T.TrainConfig(model="uwm")))["total"]
    for norm in ("none", "layernorm"):  # the authors' and a tuned recipe's heads
        n = parameter_counts(_model(predictor, head_norm=norm))["total"]
        assert abs(n / uwm - 1) <= 0.15, (predictor, norm, n, uwm)


def test_bad_predictor_settings_say_so_in_one_sentence():
    with pytest.raises(ValueError, match="unknown predictor 'rnn'"):
        VectorConfig(predictor="rnn")
    with pytest.raises(ValueError, match="hidden must be even"):
        VectorConfig(predictor="ssm", hidden=11)
