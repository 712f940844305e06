"""UWM-JEPA: the fast filter against the step-by-step reference, density invariants, rollout."""
import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from uwm import density as dm
from uwm.env import EnvConfig, N_ACTIONS
from uwm.model import UWMConfig, UWMJEPA, _chain

ENV = EnvConfig()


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
    v = dm.is_density(rho, atol=1e-6)
    assert v["hermiticity_error"] <= 1e-6
    assert v["min_eigenvalue"] >= -1e-6
    assert v["trace_error"] <= 1e-6
    if all_masked:  # no measurement: the maximally mixed state is a fixed point of U·U†
        assert torch.allclose(rho, dm.maximally_mixed((1,)), atol=1e-6)


@settings(max_examples=50, deadline=None)
@given(seqs)
def test_fast_filter_equals_reference(model, seq):
    tok, act = seq
    tokens, actions = torch.tensor([tok]), torch.tensor([act], dtype=torch.long).reshape(1, len(act))
    with torch.no_grad():
        fast = model.encode(tokens, actions)
        ref = _reference_filter(model, tokens, actions)
    assert (fast - ref).abs().max() < 2e-5


def test_prefix_scan_matches_encoder(model):
    rng = np.random.default_rng(1)
    tokens = torch.from_numpy(rng.integers(0, ENV.vocab_size, (4, 20)))
    actions = torch.from_numpy(rng.integers(0, N_ACTIONS, (4, 19)))
    with torch.no_grad():
        states = model.encoder.prefixes(tokens, actions, [0, 7, 19])
        for s, rho in zip([0, 7, 19], states):
            assert (rho - model.encode(tokens[:, : s + 1], actions[:, :s])).abs().max() < 2e-5


def test_chain_orders_products():
    G = torch.randn(3, 5, 4, 4, dtype=torch.complex128)
    ref = G[:, 0]
    for j in range(1, 5):
        ref = G[:, j] @ ref
    assert torch.allclose(_chain(G), ref)


def test_predictor_gathers_per_action_unitaries(model):
    H = model.predictor.hamiltonians()
    for i, a in enumerate([-2, -1, 0, 1, 2]):
        Ha = model.predictor.H0() + a * model.predictor.H1()
        assert torch.allclose(H[i], Ha, atol=1e-6)
    rho = dm.maximally_mixed((2,))
    rho = dm.measure(rho, model.encoder.measurement_ops()[3])
    acts = torch.tensor([[0, 4, 2], [1, 1, 3]])
    with torch.no_grad():
        fast = model.predict(rho, acts)
        U = model.predictor(exact=True)
        slow = rho
        for j in range(3):
            slow = dm.conjugate(slow, U[acts[:, j]])
    assert (fast - slow).abs().max() < 1e-5


@pytest.mark.parametrize("dtype,tol", [(torch.complex64, 1e-6), (torch.complex128, 1e-12)])
def test_thirty_step_rollout_preserves_spectrum(model, dtype, tol):
    H = model.predictor.hamiltonians().detach().to(dtype)
    U = dm.unitary(H, 1.0)
    rng = np.random.default_rng(2)
    tokens = torch.from_numpy(rng.integers(0, ENV.n_bins, (8, 15)))
    with torch.no_grad():
        rho = model.encode(tokens, torch.from_numpy(rng.integers(0, N_ACTIONS, (8, 14)))).to(dtype)
    lam0 = dm.spectrum(rho)
    for a in rng.integers(0, N_ACTIONS, (30, 8)):
        rho = dm.conjugate(rho, U[torch.from_numpy(a)])
    assert (dm.spectrum(rho) - lam0).abs().max() < tol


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
        assert (model.encode(tokens, actions) - _reference_filter(model, tokens, actions)).abs().max() < 2e-5


@pytest.mark.parametrize("dtype", [torch.complex64, torch.complex128])
def test_readout_map_equals_partial_trace_features(model, dtype):
    torch.manual_seed(0)
    rho = dm.random_density((5,), 16, dtype=dtype)
    ref = model.cfg.feature_scale * dm.features(dm.partial_trace_env(rho))
    tol = 1e-6 if dtype == torch.complex64 else 1e-12
    assert torch.allclose(model.latent(rho), ref, atol=tol)
    assert torch.allclose(model.latent(rho.mH.mH), ref, atol=tol)  # conj views are resolved


def test_step_operators_match_the_modules(model):
    """The batched tables equal each module's own K(o) and U(a) (online, predictor, target)."""
    with torch.no_grad():
        ops = model.step_operators()
        pairs = [(ops["encoder"][0], model.encoder.measurement_ops()),
                 (ops["encoder"][1], model.encoder.dyn(exact=False)),
                 (ops["predictor"], model.predictor(exact=False)),
                 (ops["target"][0], model.target_encoder.measurement_ops()),
                 (ops["target"][1], model.target_encoder.dyn(exact=False))]
    for fast, ref in pairs:
        assert torch.allclose(fast, ref, atol=1e-6)


def test_commutator_ratio_is_zero_without_action_term():
    torch.manual_seed(0)
    m = UWMJEPA(UWMConfig(), ENV)
    with torch.no_grad():
        m.predictor.H1.theta.zero_()
    assert m.commutator_ratio() == 0.0 and m.action_ratio() == 0.0
