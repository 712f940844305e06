"""Experiment 01 (uwm.experiments.invariants): its rollout measures the predictor, not the
rounding of the state it is handed."""
import numpy as np
import torch

import tolerances as tol
from uwm import density as dm
from uwm.env import EnvConfig
from uwm.experiments.invariants import compute as invariants
from uwm.model import UWMConfig, UWMJEPA


def test_a_state_hermitian_only_to_float32_rounding_rolls_within_the_bound():
    """An encoder's A A† is Hermitian only to float32 rounding, with the error in the triangle a
    CPU's code path picks; the complex128 drift must stay within the claim's rounding bound all
    the same (it was the asymmetry itself, 7e-9, under MKL's COMPATIBLE branch)."""
    torch.manual_seed(0)
    model = UWMJEPA(UWMConfig(), EnvConfig()).eval()
    A = torch.randn(8, 16, 16, dtype=torch.complex64)
    rho = A @ A.mH
    rho = rho / dm.trace(rho).real[..., None, None]
    skew = torch.zeros_like(rho)
    skew[..., 0, 1], skew[..., 1, 0] = 3e-8, -3e-8  # one triangle off, as a kernel's summation order leaves it
    actions = np.random.default_rng(0).integers(0, 5, (8, invariants.N_STEPS))
    with torch.no_grad():
        out = invariants._trajectory(model, rho + skew, actions, torch.complex128)
        clean = invariants._trajectory(model, dm.hermitian(rho + skew), actions, torch.complex128)
    bound = tol.rollout(torch.complex128, steps=invariants.N_STEPS, d=16)
    assert max(out["spectrum_drift"]) <= bound
    assert np.allclose(out["purity"], clean["purity"], rtol=0, atol=bound)
