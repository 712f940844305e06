"""Property tests of uwm.density against explicit formulas and scipy references.

Random objects are drawn from a torch.Generator seeded by hypothesis, so every failure is
reproducible from the printed seed. Tolerances are set a few times above the measured worst
case, so a wrong index convention or a missing conjugation fails by orders of magnitude.
"""

import math

import numpy as np
import pytest
import scipy.linalg
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from uwm import density as D

SEEDS = st.integers(0, 2**31 - 1)
CHEAP = settings(max_examples=300, deadline=None)
MEDIUM = settings(max_examples=100, deadline=None)
DTYPES = [torch.complex64, torch.complex128]
TOL = {torch.complex64: 1e-6, torch.complex128: 1e-12}


def gen(seed):
    return torch.Generator().manual_seed(seed)


def random_matrix(shape, g, dtype=torch.complex128):
    """Unstructured complex matrix (not Hermitian): the index tests must not rely on symmetry."""
    rdt = torch.float64 if dtype == torch.complex128 else torch.float32
    return torch.complex(torch.randn(shape, generator=g, dtype=rdt), torch.randn(shape, generator=g, dtype=rdt))


def hermitian_with_norm(g, d, norm, dtype):
    """Random Hermitian H with spectral norm exactly `norm` (drawn in double, then cast)."""
    H = D.random_hermitian((), d, generator=g)
    return (H / torch.linalg.matrix_norm(H, ord=2) * norm).to(dtype)


# --------------------------------------------------------------------------------------------
# tensor-product structure


@CHEAP
@given(seed=SEEDS, batch=st.integers(1, 3))
def test_partial_trace_matches_index_formula(seed, batch):
    rho = random_matrix((batch, 16, 16), gen(seed))
    expected = np.zeros((batch, 8, 8), dtype=complex)
    r = rho.numpy()
    for i in range(8):
        for j in range(8):
            expected[:, i, j] = sum(r[:, i * 2 + e, j * 2 + e] for e in range(2))
    np.testing.assert_allclose(D.partial_trace_env(rho).numpy(), expected, rtol=0, atol=1e-12)


def test_partial_trace_of_product_state():
    # Tr_env (A (x) B) = A tr B: pins the system-first convention (an env-first reshape gives B tr A)
    g = gen(0)
    A, B = random_matrix((8, 8), g), random_matrix((2, 2), g)
    got = D.partial_trace_env(torch.kron(A, B))
    torch.testing.assert_close(got, A * torch.trace(B), rtol=0, atol=1e-12)


@CHEAP
@given(seed=SEEDS)
def test_lift_is_kron_with_env_identity(seed):
    g = gen(seed)
    K = random_matrix((2, 8, 8), g)
    L = D.lift(K)
    assert L.shape == (2, 16, 16)
    for b in range(2):
        torch.testing.assert_close(L[b], torch.kron(K[b], torch.eye(2, dtype=K.dtype)), rtol=0, atol=0)
    blocks = L.reshape(2, 8, 2, 8, 2)  # (b, s, e, t, f)
    torch.testing.assert_close(blocks[:, :, 0, :, 0], K, rtol=0, atol=0)
    torch.testing.assert_close(blocks[:, :, 1, :, 1], K, rtol=0, atol=0)
    assert blocks[:, :, 0, :, 1].abs().max() == 0 and blocks[:, :, 1, :, 0].abs().max() == 0


@CHEAP
@given(seed=SEEDS)
def test_lift_and_partial_trace_are_adjoint(seed):
    # tr(rho (K (x) I)) = tr(rho_S K): the reduced state is exactly what system observables see
    g = gen(seed)
    rho = D.random_density((3,), 16, generator=g)
    K = random_matrix((3, 8, 8), g)
    lhs = D.trace(rho @ D.lift(K))
    rhs = D.trace(D.partial_trace_env(rho) @ K)
    torch.testing.assert_close(lhs, rhs, rtol=0, atol=1e-12)


# --------------------------------------------------------------------------------------------
# generators and unitaries


@CHEAP
@given(seed=SEEDS, dtype=st.sampled_from([torch.float32, torch.float64]))
def test_hermitian_from_params(seed, dtype):
    g = gen(seed)
    re = torch.randn(4, 5, 5, generator=g, dtype=dtype)
    im = torch.randn(4, 5, 5, generator=g, dtype=dtype)
    H = D.hermitian_from_params(re, im)
    assert H.dtype == D._complex_dtype(dtype)
    torch.testing.assert_close(H, D.dagger(H), rtol=0, atol=0)
    torch.testing.assert_close(H.real, (re + re.transpose(-2, -1)) / 2)
    torch.testing.assert_close(H.imag, (im - im.transpose(-2, -1)) / 2)
    torch.testing.assert_close(D.hermitian(torch.complex(re, im)), H, rtol=0, atol=0)


@CHEAP
@given(seed=SEEDS, d=st.integers(1, 9))
def test_hermitian_vector_roundtrip(seed, d):
    g = gen(seed)
    theta = torch.randn(3, d * d, generator=g, dtype=torch.float64)
    H = D.hermitian_from_vector(theta, d)
    torch.testing.assert_close(H, D.dagger(H), rtol=0, atol=0)
    torch.testing.assert_close(D.hermitian_to_vector(H), theta, rtol=0, atol=0)
    torch.testing.assert_close(torch.diagonal(H, dim1=-2, dim2=-1).real, theta[:, :d], rtol=0, atol=0)


@MEDIUM
@given(seed=SEEDS, norm=st.floats(0.0, 5.0), dtype=st.sampled_from(DTYPES), upcast=st.booleans())
def test_unitary_matches_scipy_and_eig(seed, norm, dtype, upcast):
    g = gen(seed)
    H = hermitian_with_norm(g, 16, norm, dtype)
    dt = 0.7
    U = D.unitary(H, dt, upcast=upcast)
    assert U.dtype == dtype
    ref = scipy.linalg.expm(-1j * dt * H.to(torch.complex128).numpy())
    atol = 1e-5 if dtype == torch.complex64 else 1e-12
    np.testing.assert_allclose(U.to(torch.complex128).numpy(), ref, rtol=0, atol=atol)
    torch.testing.assert_close(U, D.unitary_eig(H, dt), rtol=0, atol=atol)


@MEDIUM
@given(seed=SEEDS, norm=st.floats(0.0, 5.0), dtype=st.sampled_from(DTYPES))
def test_unitary_is_unitary(seed, norm, dtype):
    g = gen(seed)
    H = torch.stack([hermitian_with_norm(g, 16, norm, dtype) for _ in range(4)])
    U = D.unitary(H, 1.0)
    eye = torch.eye(16, dtype=dtype)
    err = (D.dagger(U) @ U - eye).abs().max().item()
    assert err < TOL[dtype], err


def test_unitary_batched_time_steps():
    g = gen(1)
    H = D.random_hermitian((5,), 16, generator=g)
    dt = torch.linspace(0.0, 1.0, 5, dtype=torch.float64)
    U = D.unitary(H, dt)
    for b in range(5):
        torch.testing.assert_close(U[b], D.unitary(H[b], float(dt[b])), rtol=0, atol=1e-13)
    torch.testing.assert_close(U[0], torch.eye(16, dtype=U.dtype), rtol=0, atol=0)
    torch.testing.assert_close(D.unitary_eig(H, dt), U, rtol=0, atol=1e-12)


def test_unitary_gradient_flows_through_upcast():
    g = gen(2)
    re = torch.randn(16, 16, generator=g, requires_grad=True)  # float32 parameters
    im = torch.randn(16, 16, generator=g, requires_grad=True)
    U = D.unitary(D.hermitian_from_params(re, im), 0.1)
    assert U.dtype == torch.complex64
    (U.real.sum() + U.imag[0, 1]).backward()
    assert re.grad is not None and torch.isfinite(re.grad).all() and re.grad.abs().sum() > 0
    assert im.grad is not None and im.grad.abs().sum() > 0


@MEDIUM
@given(seed=SEEDS, dtype=st.sampled_from(DTYPES), norm=st.floats(0.05, 5.0))
def test_thirty_step_conjugation_preserves_spectrum(seed, dtype, norm):
    g = gen(seed)
    rho = D.random_density((2,), 16, dtype=dtype, generator=g)
    U = D.unitary(hermitian_with_norm(g, 16, norm, dtype), 1.0)
    lam0, p0, s0 = D.spectrum(rho), D.purity(rho), D.von_neumann_entropy(rho)
    r = rho
    for _ in range(30):
        r = D.conjugate(r, U)
    tol = 1e-6 if dtype == torch.complex64 else 1e-12
    assert (D.spectrum(r) - lam0).abs().max().item() < tol
    assert (D.purity(r) - p0).abs().max().item() < tol
    assert (D.von_neumann_entropy(r) - s0).abs().max().item() < 10 * tol
    assert (r - rho).abs().max().item() > 1e-4 or norm < 0.1  # the state did move


# --------------------------------------------------------------------------------------------
# filter update


def positive_operator(g, kind, d=8, dtype=torch.complex128):
    """Positive system operators: full rank, rank-deficient, near-singular, exp(Hermitian)."""
    if kind == "full":
        G = random_matrix((d, d), g)
        K = G @ D.dagger(G)
    elif kind == "rank_deficient":
        r = int(torch.randint(1, d, (), generator=g))
        G = random_matrix((d, r), g)
        K = G @ D.dagger(G)
    elif kind == "near_singular":
        V = D.random_unitary((), d, generator=g)
        lam = torch.logspace(0, -7, d, dtype=torch.float64)
        K = (V * lam.to(V.dtype)) @ D.dagger(V)
    else:  # "exp": the models' K(o) = exp(A_o)
        K = torch.linalg.matrix_exp(D.random_hermitian((), d, scale=0.5, generator=g))
    return K.to(dtype)


@CHEAP
@given(seed=SEEDS, kind=st.sampled_from(["full", "rank_deficient", "near_singular", "exp"]),
       dtype=st.sampled_from(DTYPES))
def test_measure_keeps_density(seed, kind, dtype):
    g = gen(seed)
    rho = D.random_density((), 16, dtype=dtype, generator=g)
    out = D.measure(rho, positive_operator(g, kind, dtype=dtype))
    assert out.dtype == dtype and torch.isfinite(out.real).all() and torch.isfinite(out.imag).all()
    v = D.is_density(out, atol=1e-6 if dtype == torch.complex64 else 1e-12)
    assert v["hermiticity_error"] == 0.0  # symmetrised exactly
    assert v["min_eigenvalue"] >= -1e-6
    assert v["trace_error"] < (1e-6 if dtype == torch.complex64 else 1e-12)


@CHEAP
@given(seed=SEEDS, dtype=st.sampled_from(DTYPES))
def test_measure_identity_and_scale(seed, dtype):
    g = gen(seed)
    rho = D.random_density((3,), 16, dtype=dtype, generator=g)
    eye = torch.eye(8, dtype=dtype).expand(3, 8, 8)
    tol = 1e-6 if dtype == torch.complex64 else 1e-14
    torch.testing.assert_close(D.measure(rho, eye), rho, rtol=0, atol=tol)
    # renormalisation: K and c K give the same state; a pre-lifted 16x16 operator is accepted
    K = positive_operator(g, "full", dtype=dtype)
    torch.testing.assert_close(D.measure(rho, 3.0 * K), D.measure(rho, K), rtol=0, atol=tol)
    torch.testing.assert_close(D.measure(rho, D.lift(K)), D.measure(rho, K), rtol=0, atol=tol)


def test_measure_explicit_formula_and_no_nan():
    g = gen(3)
    rho = D.random_density((), 16, generator=g)
    K = positive_operator(g, "full")
    L = torch.kron(K, torch.eye(2, dtype=K.dtype))
    M = L @ rho @ L.conj().T
    torch.testing.assert_close(D.measure(rho, K), M / torch.trace(M), rtol=0, atol=1e-14)
    for dtype in DTYPES:  # an annihilating K gives zeros, not NaN
        out = D.measure(rho.to(dtype), torch.zeros(8, 8, dtype=dtype))
        assert torch.isfinite(out.real).all() and out.abs().max() == 0


def test_maximally_mixed():
    rho = D.maximally_mixed((2, 3), torch.complex64)
    assert rho.shape == (2, 3, 16, 16) and rho.dtype == torch.complex64
    torch.testing.assert_close(D.purity(rho), torch.full((2, 3), 1 / 16))
    torch.testing.assert_close(D.von_neumann_entropy(rho), torch.full((2, 3), math.log(16)))
    assert D.is_density(rho)["ok"]
    rho_s = D.partial_trace_env(rho)
    assert D.features(rho_s).abs().max() == 0  # I/8 is the origin of the feature space


# --------------------------------------------------------------------------------------------
# features


def random_unit_trace_hermitian(g, d, dtype=torch.complex128):
    H = D.random_hermitian((4,), d, generator=g, dtype=dtype)
    eye = torch.eye(d, dtype=dtype)
    return H - (D.trace(H) / d)[..., None, None] * eye + eye / d  # Hermitian, tr = 1, not PSD


@CHEAP
@given(seed=SEEDS, dtype=st.sampled_from(DTYPES))
def test_features_bijection(seed, dtype):
    g = gen(seed)
    X = random_unit_trace_hermitian(g, 8, dtype)
    f = D.features(X)
    assert f.shape == (4, 63) and not f.is_complex()
    tol = 1e-6 if dtype == torch.complex64 else 1e-14
    torch.testing.assert_close(D.from_features(f), X, rtol=0, atol=tol)
    g2 = torch.randn(4, 63, generator=g, dtype=f.dtype)  # and the other way round
    torch.testing.assert_close(D.features(D.from_features(g2)), g2, rtol=0, atol=tol)


def test_features_order():
    g = gen(4)
    X = random_unit_trace_hermitian(g, 8)[0]
    f = D.features(X)
    assert f[0] == X[0, 1].real and f[6] == X[0, 7].real and f[7] == X[1, 2].real
    assert f[27] == X[6, 7].real
    assert f[28] == X[0, 1].imag and f[55] == X[6, 7].imag
    assert f[56] == X[0, 0].real - 1 / 8 and f[62] == X[6, 6].real - 1 / 8
    # the dropped last diagonal entry is recovered from the trace
    torch.testing.assert_close(D.from_features(f)[7, 7].real, X[7, 7].real, rtol=0, atol=1e-15)


# --------------------------------------------------------------------------------------------
# invariants and distances


@CHEAP
@given(seed=SEEDS, rank=st.integers(1, 16))
def test_spectral_functionals(seed, rank):
    g = gen(seed)
    rho = D.random_density((), 16, rank=rank, generator=g)
    lam = np.linalg.eigvalsh(rho.numpy())[::-1]
    np.testing.assert_allclose(D.spectrum(rho).numpy(), lam, rtol=0, atol=1e-14)
    assert (D.spectrum(rho)[:-1] >= D.spectrum(rho)[1:]).all()
    np.testing.assert_allclose(D.purity(rho).item(), (lam**2).sum(), rtol=0, atol=1e-14)
    lam_pos = lam[lam > 1e-14]
    np.testing.assert_allclose(D.von_neumann_entropy(rho).item(), -(lam_pos * np.log(lam_pos)).sum(),
                               rtol=0, atol=1e-12)
    if rank == 1:
        assert abs(D.von_neumann_entropy(rho).item()) < 1e-10
        assert abs(D.purity(rho).item() - 1) < 1e-12


@CHEAP
@given(seed=SEEDS)
def test_hs_distance(seed):
    g = gen(seed)
    a, b = D.random_density((3,), 16, generator=g), D.random_density((3,), 16, generator=g)
    diff = (a - b).numpy()
    ref = np.sqrt((np.abs(diff) ** 2).sum((-2, -1)))
    np.testing.assert_allclose(D.hs_distance(a, b).numpy(), ref, rtol=1e-13)
    np.testing.assert_allclose(D.hs_distance_sq(a, b).numpy(), ref**2, rtol=1e-13)
    assert D.hs_distance(a, a).abs().max() == 0


def test_commutator_ratio():
    g = gen(5)
    H0 = D.random_hermitian((), 16, generator=g)
    assert D.commutator_ratio(H0, H0 @ H0).item() < 1e-12  # commuting pair
    H1 = D.random_hermitian((), 16, generator=g)
    r = D.commutator_ratio(H0, H1).item()
    assert 0.3 < r <= math.sqrt(2)
    assert abs(D.commutator_ratio(3.0 * H0, 0.01 * H1).item() - r) < 1e-12  # scale-free
    X = torch.tensor([[0, 1], [1, 0]], dtype=torch.complex128)
    Z = torch.tensor([[1, 0], [0, -1]], dtype=torch.complex128)
    assert abs(D.commutator_ratio(X, Z).item() - math.sqrt(2)) < 1e-15  # ||[X,Z]|| = 2 sqrt 2, ||X|| = ||Z|| = sqrt 2


def test_is_density_flags_each_violation():
    rho = D.random_density((), 4, generator=gen(6))
    assert D.is_density(rho)["ok"]
    skew = rho.clone()
    skew[0, 1] += 1e-3
    v = D.is_density(skew)
    assert not v["ok"] and v["hermiticity_error"] == pytest.approx(1e-3, rel=1e-6)
    v = D.is_density(torch.diag(torch.tensor([1.2, -0.2, 0, 0], dtype=torch.complex128)))
    assert not v["ok"] and v["min_eigenvalue"] == pytest.approx(-0.2) and v["trace_error"] < 1e-15
    v = D.is_density(2 * rho)
    assert not v["ok"] and v["trace_error"] == pytest.approx(1.0)


# --------------------------------------------------------------------------------------------
# Theorem S1 and Corollary S2


@CHEAP
@given(seed=SEEDS, d=st.sampled_from([2, 3, 4, 8, 16]), rank_rho=st.integers(1, 16), rank_sigma=st.integers(1, 16))
def test_closed_form_bounds_every_unitary_and_is_attained(seed, d, rank_rho, rank_sigma):
    g = gen(seed)
    rho = D.random_density((), d, rank=min(rank_rho, d), generator=g)
    sigma = D.random_density((), d, rank=min(rank_sigma, d), generator=g)
    bound = D.spectrum_mismatch(rho, sigma)
    U = D.random_unitary((32,), d, generator=g)
    losses = D.orbit_loss(U, rho, sigma)
    assert (losses >= bound - 1e-14).all()  # Corollary S1: no unitary beats the bound
    U_star = D.aligning_unitary(rho, sigma)
    torch.testing.assert_close(D.dagger(U_star) @ U_star, torch.eye(d, dtype=U_star.dtype), rtol=0, atol=1e-13)
    assert abs(D.orbit_loss(U_star, rho, sigma) - bound).item() < 1e-14  # the bound is attained
    aligned = D.conjugate(rho, U_star)  # sigma's eigenvectors, rho's eigenvalues
    torch.testing.assert_close(D.spectrum(aligned), D.spectrum(rho), rtol=0, atol=1e-14)
    torch.testing.assert_close(aligned @ sigma, sigma @ aligned, rtol=0, atol=1e-14)
    assert abs(D.spectrum_mismatch(rho, sigma) - D.spectrum_mismatch(sigma, rho)).item() < 1e-16


@CHEAP
@given(seed=SEEDS, d=st.sampled_from([2, 4, 16]))
def test_orbit_projection_removes_the_floor(seed, d):
    g = gen(seed)
    rho, sigma = D.random_density((2,), d, generator=g), D.random_density((2,), d, generator=g)
    proj = D.orbit_projection(rho, sigma)
    assert D.is_density(proj, atol=1e-12)["ok"]
    assert D.spectrum_mismatch(rho, proj).abs().max().item() < 1e-28
    U_star = D.aligning_unitary(rho, proj)
    assert D.orbit_loss(U_star, rho, proj).max().item() < 1e-28
    # the projection keeps sigma's eigenvectors, is the nearest orbit point, and is U* rho U*^dagger
    torch.testing.assert_close(proj @ sigma, sigma @ proj, rtol=0, atol=1e-14)
    torch.testing.assert_close(D.hs_distance_sq(proj, sigma), D.spectrum_mismatch(rho, sigma), rtol=0, atol=1e-14)
    torch.testing.assert_close(proj, D.conjugate(rho, D.aligning_unitary(rho, sigma)), rtol=0, atol=1e-14)


def test_random_unitary_is_haar_like():
    U = D.random_unitary((2000,), 2, generator=gen(7))
    torch.testing.assert_close(D.dagger(U) @ U, torch.eye(2, dtype=U.dtype).expand(2000, 2, 2), rtol=0, atol=1e-13)
    # Haar on U(2): E|U_00|^2 = 1/2 and E U_00 = 0
    assert abs((U[:, 0, 0].abs() ** 2).mean().item() - 0.5) < 0.03
    assert U[:, 0, 0].mean().abs().item() < 0.05


# -- the eigh-based exponential of the training path ------------------------------------------
@pytest.mark.parametrize("c", [1.0, -1j, -0.3j])
def test_expm_hermitian_matches_matrix_exp_and_gradient(c):
    import scipy.linalg

    g = torch.Generator().manual_seed(5)
    H = D.random_hermitian((4,), 16, scale=0.7, dtype=torch.complex128, generator=g)
    H.requires_grad_(True)
    Y, R = D.expm_hermitian(H, c), torch.linalg.matrix_exp(c * H)
    assert (Y - R).abs().max() < 1e-12
    S = scipy.linalg.expm(c * H[0].detach().numpy())
    assert abs(Y[0].detach().numpy() - S).max() < 1e-12
    W = torch.randn(4, 16, 16, dtype=torch.complex128, generator=g)
    g1, = torch.autograd.grad((Y * W).real.sum() + (Y.abs() ** 2).sum(), H)
    g2, = torch.autograd.grad((R * W).real.sum() + (R.abs() ** 2).sum(), H)
    assert (g1 - g2).abs().max() < 1e-10


def test_expm_hermitian_gradient_at_degenerate_spectrum():
    lam = torch.tensor([1.0, 1.0, 2.0, 2.0], dtype=torch.float64)
    H = torch.diag_embed(lam).to(torch.complex128).requires_grad_(True)
    W = torch.randn(4, 4, dtype=torch.complex128, generator=torch.Generator().manual_seed(1))
    g1, = torch.autograd.grad((D.expm_hermitian(H, -1j) * W).real.sum(), H)
    g2, = torch.autograd.grad((torch.linalg.matrix_exp(-1j * H) * W).real.sum(), H)
    assert (g1 - g2).abs().max() < 1e-10
