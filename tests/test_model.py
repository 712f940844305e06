"""UWM-JEPA: the fast filter against the step-by-step reference, density invariants, rollout."""
import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

import tolerances as tol
from uwm import density as dm
from uwm.env import EnvConfig, N_ACTIONS
from uwm.model import UWMConfig, UWMJEPA, chain

ENV = EnvConfig()
C64 = torch.complex64
D = 16
"""d_sys × d_env: every product below is of 16 × 16 complex64 matrices of norm ≤ 1."""
PRODUCT = tol.rounding(C64, n=D)
"""One 16 × 16 complex64 product of factors of norm ≤ 1 (unitaries, K(o), states), entrywise."""


def _step(model) -> float:
    """One filter step of the fast path against the step-by-step reference: U(a) by the
    eigendecomposition (fast) or by Padé in complex128 rounded to complex64 (reference), whose
    error enters ρ from both sides, and the products of both paths (the fast one's factor and
    tree, the reference's sandwich, symmetrisation and conjugation: 6)."""
    H = model.encoder.dyn.hamiltonians().detach() * model.cfg.dt
    norm = float(torch.linalg.matrix_norm(H, ord=2).max())
    return 2 * tol.expm(C64, D, norm, method="eigh") + 6 * PRODUCT


@pytest.fixture(scope="module")
def model():
    torch.manual_seed(0)
    return UWMJEPA(UWMConfig(), ENV)


def _reference_filter(model, tokens, actions):
    """The paper's recurrence, one measurement and one conjugation at a time."""
    K = model.encoder.measurement_ops()
    U = model.encoder.dyn(exact=True)
    rho = dm.maximally_mixed((tokens.shape[0],), torch.complex64)
    for j in range(tokens.shape[1]):
        rho = dm.measure(rho, K[tokens[:, j]])
        if j < actions.shape[1]:
            rho = dm.conjugate(rho, U[actions[:, j]])
    return rho


seqs = st.integers(1, 25).flatmap(lambda T: st.tuples(
    st.lists(st.integers(0, ENV.vocab_size - 1), min_size=T, max_size=T),
    st.lists(st.integers(0, N_ACTIONS - 1), min_size=T - 1, max_size=T - 1)))


@settings(max_examples=200, deadline=None)
@given(seqs, st.booleans())
def test_encoder_state_is_a_density_matrix(model, seq, all_masked):
    tok, act = seq
    tokens = torch.tensor([tok])
    if all_masked:
        tokens = torch.full_like(tokens, ENV.mask_token)
    actions = torch.tensor([act], dtype=torch.long).reshape(1, len(act))
    with torch.no_grad():
        rho = model.encode(tokens, actions)
    # ρ = A A†/tr(A A†): entries (i, j) and (j, i) are two length-16 inner products and a
    # division, each within γ of tr(A A†) (Cauchy–Schwarz); A A† itself is PSD whatever A's
    # error, so the smallest eigenvalue errs by that rounding and the eigensolver's
    herm = 2 * tol.rounding(C64, n=D + 1)
    v = dm.is_density(rho, atol=herm)
    assert v["hermiticity_error"] <= herm
    assert v["min_eigenvalue"] >= -(herm + tol.eigh(C64, D))
    assert v["trace_error"] <= tol.rounding(torch.float32, n=D + 1)  # 16 diagonal entries / tr
    if all_masked:  # no measurement: the maximally mixed state is a fixed point of U·U†
        # A is a product of len(tok) − 1 unitaries, each unitary to its exponential's error
        # and each product rounding: A A† = I + E, and ρ = I/16 + O(E/16)
        atol = len(tok) * _step(model) / D
        assert torch.allclose(rho, dm.maximally_mixed((1,)), rtol=0, atol=atol)


@settings(max_examples=50, deadline=None)
@given(seqs)
def test_fast_filter_equals_reference(model, seq):
    tok, act = seq
    tokens, actions = torch.tensor([tok]), torch.tensor([act], dtype=torch.long).reshape(1, len(act))
    with torch.no_grad():
        fast = model.encode(tokens, actions)
        ref = _reference_filter(model, tokens, actions)
    assert (fast - ref).abs().max() <= len(tok) * _step(model)


def test_prefix_scan_matches_encoder(model):
    rng = np.random.default_rng(1)
    tokens = torch.from_numpy(rng.integers(0, ENV.vocab_size, (4, 20)))
    actions = torch.from_numpy(rng.integers(0, N_ACTIONS, (4, 19)))
    with torch.no_grad():
        states = model.encoder.prefixes(tokens, actions, [0, 7, 19])
        for s, rho in zip([0, 7, 19], states):
            # the scan's U(a) are Padé's, the encoder's eigh's; the scan renormalises each step
            assert (rho - model.encode(tokens[:, : s + 1], actions[:, :s])).abs().max() <= (s + 1) * _step(model)


def test_chain_orders_products():
    G = torch.randn(3, 5, 4, 4, dtype=torch.complex128)
    ref, bound = G[:, 0], G[:, 0].abs()
    for j in range(1, 5):
        ref, bound = G[:, j] @ ref, G[:, j].abs() @ bound
    # either order of 4 chained length-4 products is within γ_16 |G4|⋯|G0| of the exact one
    # (Higham §3.5, entrywise); a wrong order errs by O(|G|⁵)
    atol = tol.rounding(torch.complex128, n=4 * 4, scale=float(bound.max()))
    assert torch.allclose(chain(G), ref, rtol=0, atol=atol)


def test_predictor_gathers_per_action_unitaries(model):
    H = model.predictor.hamiltonians()
    for i, a in enumerate([-2, -1, 0, 1, 2]):
        Ha = model.predictor.H0() + a * model.predictor.H1()
        # a·H1 is exact (|a| ≤ 2), the sum one rounding either way
        assert torch.allclose(H[i], Ha, rtol=0, atol=tol.rounding(C64, n=1, scale=float(Ha.detach().abs().max())))
    rho = dm.maximally_mixed((2,))
    rho = dm.measure(rho, model.encoder.measurement_ops()[3])
    acts = torch.tensor([[0, 4, 2], [1, 1, 3]])
    with torch.no_grad():
        fast = model.predict(rho, acts)
        U = model.predictor(exact=True)
        slow = rho
        for j in range(3):
            slow = dm.conjugate(slow, U[acts[:, j]])
    # the same three U(a), multiplied in two orders: W's two products and W ρ W† (4) against
    # three sandwiches (6)
    assert (fast - slow).abs().max() <= (4 + 6) * PRODUCT


@pytest.mark.parametrize("dtype", [torch.complex64, torch.complex128])
def test_thirty_step_rollout_preserves_spectrum(model, dtype):
    """Within the invariants claim's own bound (`tolerances.rollout`); a predictor that is not
    unitary drifts by about ‖U†U − I‖ a step, orders of magnitude above it in complex128."""
    H = model.predictor.hamiltonians().detach().to(dtype)
    U = dm.unitary(H, 1.0)
    rng = np.random.default_rng(2)
    tokens = torch.from_numpy(rng.integers(0, ENV.n_bins, (8, 15)))
    with torch.no_grad():
        rho = model.encode(tokens, torch.from_numpy(rng.integers(0, N_ACTIONS, (8, 14)))).to(dtype)
    # the encoder's ρ is Hermitian to complex64 rounding only (exactly so on some BLAS paths,
    # not on MKL's COMPATIBLE branch); eigh reads one triangle, so symmetrise first: the
    # invariant is the conjugation's, not the encoder's
    rho = dm.hermitian(rho)
    lam0 = dm.spectrum(rho.to(torch.complex128))  # in double: the rollout's rounding, not eigh's
    for a in rng.integers(0, N_ACTIONS, (30, 8)):
        rho = dm.conjugate(rho, U[torch.from_numpy(a)])
    drift = (dm.spectrum(rho.to(torch.complex128)) - lam0).abs().max()
    assert drift <= tol.rollout(dtype, steps=30, d=D)


def test_parameter_counts():
    """The authors' LSTM-JEPA-CF to the parameter; UWM-JEPA (no learned head, see UWMConfig.head)
    has 2048, and the width-12 LSTM of notebook 05 is within 15 % of it (protocol §3)."""
    from uwm.experiments.action_binding.compute import MATCHED_MLP_HIDDEN
    from uwm.baselines import VectorConfig, VectorJEPA, parameter_counts

    uwm, lstm = parameter_counts(UWMJEPA()), parameter_counts(VectorJEPA())
    assert lstm == {"encoder": 1298, "predictor": 1740, "projection": 1612,
                    "predictor_head": 1612, "total": 6262}
    assert uwm == {"encoder": 16 * 64 + 2 * 256, "predictor": 2 * 256, "total": 2048}
    matched = parameter_counts(VectorJEPA(VectorConfig(mlp_hidden=MATCHED_MLP_HIDDEN)))["total"]
    assert abs(matched - uwm["total"]) / uwm["total"] < 0.15


def test_target_encoder_gets_no_gradient(model):
    tokens = torch.zeros(2, 6, dtype=torch.long)
    actions = torch.zeros(2, 5, dtype=torch.long)
    h = model.project_target(model.encode(tokens, actions, target=True))
    assert not h.requires_grad


def test_fast_filter_skips_batch_masked_steps_exactly(model):
    """Steps masked in the whole batch take the U-only path, steps masked in some sequences the
    U·K path: both agree with the step-by-step filter (stride-3 masks plus stray masks)."""
    rng = np.random.default_rng(3)
    tokens = rng.integers(0, ENV.n_bins, (6, 20))
    tokens[:, np.arange(20) % 3 != 0] = ENV.mask_token  # masked in every sequence
    tokens[rng.random((6, 20)) < 0.2] = ENV.mask_token  # and some only in a few
    tokens, actions = torch.from_numpy(tokens), torch.from_numpy(rng.integers(0, N_ACTIONS, (6, 19)))
    with torch.no_grad():
        assert (model.encode(tokens, actions) - _reference_filter(model, tokens, actions)).abs().max() <= 20 * _step(model)


@pytest.mark.parametrize("dtype", [torch.complex64, torch.complex128])
def test_readout_map_equals_partial_trace_features(model, dtype):
    torch.manual_seed(0)
    rho = dm.random_density((5,), 16, dtype=dtype)
    ref = model.cfg.feature_scale * dm.features(dm.partial_trace_env(rho))
    # the map is a (512 × 63) matmul whose columns have at most 2 nonzeros (the partial trace's
    # two terms, one per feature) against the reference's 2-term sum: 2 roundings, then × scale
    atol = tol.rounding(dtype, n=2 + 1, scale=model.cfg.feature_scale * float(rho.abs().max()))
    assert torch.allclose(model.latent(rho), ref, rtol=0, atol=atol)
    assert torch.allclose(model.latent(rho.mH.mH), ref, rtol=0, atol=atol)  # conj views are resolved


def test_step_operators_match_the_modules(model):
    """The batched tables equal each module's own K(o) and U(a) (online, predictor, target)."""
    with torch.no_grad():
        ops = model.step_operators()
        pairs = [(ops["encoder"][0], model.encoder.measurement_ops()),
                 (ops["encoder"][1], model.encoder.dyn(exact=False)),
                 (ops["predictor"], model.predictor(exact=False)),
                 (ops["target"][0], model.target_encoder.measurement_ops()),
                 (ops["target"][1], model.target_encoder.dyn(exact=False))]
    for fast, ref in pairs:  # the same eigh-based exponentials, batched against one module's
        assert torch.allclose(fast, ref, rtol=0, atol=tol.expm(C64, D, norm=_norm(ref), method="eigh"))


def _norm(M) -> float:
    return float(torch.linalg.matrix_norm(M.to(torch.complex128), ord=2).max())


def test_commutator_ratio_is_zero_without_action_term():
    torch.manual_seed(0)
    m = UWMJEPA(UWMConfig(), ENV)
    with torch.no_grad():
        m.predictor.H1.theta.zero_()
    assert m.commutator_ratio() == 0.0 and m.action_ratio() == 0.0
