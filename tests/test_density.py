"""Property tests of uwm.density against explicit formulas and scipy references.

Random objects are drawn from a torch.Generator seeded by hypothesis, so every failure is
reproducible from the printed seed. Tolerances are derived from the dtype and the operation
(`tests/tolerances.py`: summation bounds γ_n, condition numbers, steps), never measured, so
they hold on any CPU code path; a wrong index convention or a missing conjugation still fails
by orders of magnitude.
"""

import math

import numpy as np
import pytest
import scipy.linalg
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

import tolerances as tol
from uwm import density as D

SEEDS = st.integers(0, 2**31 - 1)
CHEAP = settings(max_examples=300, deadline=None)
MEDIUM = settings(max_examples=100, deadline=None)
DTYPES = [torch.complex64, torch.complex128]
C128 = torch.complex128


def real(dtype):
    return torch.float64 if dtype == torch.complex128 else torch.float32


def unitary(H, dt, **kw):
    """`D.unitary` of one H, computed in a batch of two: the path the package takes (its U(a)
    tables are batches of five). torch 2.13's degree-8 Taylor step for a matrix alone has a
    wrong coefficient (pytorch/pytorch#196592, fixed in a later release): up to 1e-12 off in
    double at ‖H dt‖ ≈ 0.02, a defect of the library, not rounding, which no tolerance here
    would cover honestly."""
    return D.unitary(torch.stack([H, H]), dt, **kw)[0]


def unitarity(dtype, norm: float) -> float:
    """|U†U − I| of `D.unitary`: U is Padé's exp in complex128 (`tol.expm`), rounded once to
    `dtype` (each entry within eps(dtype) of itself, |U_ij| ≤ 1), and U†U is a length-16 inner
    product, within γ of Σ|U_ki||U_kj| ≤ 1 (Cauchy–Schwarz)."""
    return tol.expm(C128, 16, norm) + 2 * tol.eps(dtype) + tol.rounding(dtype, n=16)


def sandwich(L, rho, M) -> float:
    """max |L| |ρ| |L|† / tr(M): the scale, relative to the normalised result, of the entrywise
    rounding of M = L ρ L† (Higham §3.5); large for a near-singular L."""
    S = L.abs() @ rho.abs() @ L.abs().transpose(-2, -1)
    return float((S.amax((-2, -1)) / D.trace(M).real.abs()).max())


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
    atol = tol.rounding(C128, n=2, scale=2 * float(rho.abs().max()))  # a 2-term sum, in any order
    np.testing.assert_allclose(D.partial_trace_env(rho).numpy(), expected, rtol=0, atol=atol)


def test_partial_trace_of_product_state():
    # Tr_env (A (x) B) = A tr B: pins the system-first convention (an env-first reshape gives B tr A)
    g = gen(0)
    A, B = random_matrix((8, 8), g), random_matrix((2, 2), g)
    got = D.partial_trace_env(torch.kron(A, B))
    # A_st·B_00 + A_st·B_11 against A_st·(B_00 + B_11): two products and a sum each way
    scale = float(A.abs().max() * (B[0, 0].abs() + B[1, 1].abs()))
    torch.testing.assert_close(got, A * torch.trace(B), rtol=0, atol=tol.rounding(C128, n=2, scale=scale))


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
    # each side a chain of at most 16 + 16 sums over Σ|ρ_ij||L_ji| (γ_n of fact 2, rigorous)
    scale = float(D.trace(rho.abs() @ D.lift(K).abs()).abs().max())
    torch.testing.assert_close(lhs, rhs, rtol=0, atol=tol.rounding(C128, n=32, scale=scale))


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
    # exact: the same sum either way (IEEE addition commutes) and halving is exact
    torch.testing.assert_close(H.real, (re + re.transpose(-2, -1)) / 2, rtol=0, atol=0)
    torch.testing.assert_close(H.imag, (im - im.transpose(-2, -1)) / 2, rtol=0, atol=0)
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
    U = unitary(H, dt, upcast=upcast)
    assert U.dtype == dtype
    ref = scipy.linalg.expm(-1j * dt * H.to(torch.complex128).numpy())
    pade = tol.expm(C128, 16, norm * dt)  # torch's Taylor and scipy's Padé schemes in complex128
    if dtype == torch.complex64 and not upcast:
        pade = tol.expm(dtype, 16, norm * dt)  # Padé in complex64 itself
    # the upcast result is the complex128 one rounded once (|U_ij| ≤ 1): within eps of it, so a
    # lost upcast (complex64 Padé, 1e-6 off at ‖H dt‖ = 1) fails
    atol = pade + (tol.eps(dtype) if dtype == torch.complex64 and upcast else 0.0)
    np.testing.assert_allclose(U.to(torch.complex128).numpy(), ref, rtol=0, atol=atol)
    eig = tol.expm(dtype, 16, norm * dt, method="eigh")  # `unitary_eig` in H's own dtype
    torch.testing.assert_close(U, D.unitary_eig(H, dt), rtol=0, atol=atol + eig)


@MEDIUM
@given(seed=SEEDS, norm=st.floats(0.0, 5.0), dtype=st.sampled_from(DTYPES))
def test_unitary_is_unitary(seed, norm, dtype):
    g = gen(seed)
    H = torch.stack([hermitian_with_norm(g, 16, norm, dtype) for _ in range(4)])
    U = D.unitary(H, 1.0)
    eye = torch.eye(16, dtype=dtype)
    err = (D.dagger(U) @ U - eye).abs().max().item()
    assert err <= unitarity(dtype, norm), err


def test_unitary_batched_time_steps():
    g = gen(1)
    H = D.random_hermitian((5,), 16, generator=g)
    dt = torch.linspace(0.0, 1.0, 5, dtype=torch.float64)
    U = D.unitary(H, dt)
    norm = float(torch.linalg.matrix_norm(H, ord=2).max())  # dt ≤ 1
    # batched against one at a time: two evaluations of torch's Taylor scheme (‖H dt‖ ≥ 3 here
    # for b > 0, far from the one-matrix degree-8 defect of `unitary` above; b = 0 is exp(0))
    for b in range(5):
        torch.testing.assert_close(U[b], D.unitary(H[b], float(dt[b])), rtol=0, atol=tol.expm(C128, 16, norm))
    torch.testing.assert_close(U[0], torch.eye(16, dtype=U.dtype), rtol=0, atol=0)  # exp(0) = I exactly
    atol = tol.expm(C128, 16, norm) + tol.expm(C128, 16, norm, method="eigh")
    torch.testing.assert_close(D.unitary_eig(H, dt), U, rtol=0, atol=atol)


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
    U = unitary(hermitian_with_norm(g, 16, norm, dtype), 1.0)
    hi = lambda x: x.to(C128)  # noqa: E731  invariants measured in double: the rollout's rounding
    lam0, p0, s0 = D.spectrum(hi(rho)), D.purity(hi(rho)), D.von_neumann_entropy(hi(rho))
    r = rho
    for _ in range(30):
        r = D.conjugate(r, U)
    # the invariants claim's bound, plus U's own distance from unitarity, 30 times, from both sides
    bound = tol.rollout(dtype, steps=30, d=16) + 2 * 30 * unitarity(dtype, norm)
    assert (D.spectrum(hi(r)) - lam0).abs().max().item() <= bound
    assert (D.purity(hi(r)) - p0).abs().max().item() <= 2 * bound  # Σλ²: |Δp| ≤ 2 Σλ|Δλ|
    # S = −Σλ log λ: |ΔS| ≤ Σ|1 + log λ|·|Δλ| (first order; rank-deficient states have none here)
    entropy = float((1 + lam0.clamp_min(1e-300).log()).abs().sum(-1).max())
    assert (D.von_neumann_entropy(hi(r)) - s0).abs().max().item() <= entropy * bound
    assert (r - rho).abs().max().item() > 1e-4 or norm < 0.1  # the state did move (not a tolerance)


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
    K = positive_operator(g, kind, dtype=dtype)
    out = D.measure(rho, K)
    assert out.dtype == dtype and torch.isfinite(out.real).all() and torch.isfinite(out.imag).all()
    L = D.lift(K)
    v = D.is_density(out)
    assert v["hermiticity_error"] == 0.0  # symmetrised exactly
    # exact L ρ L† is PSD; its two length-16 products err by γ of |L||ρ||L|† (relative to the
    # trace: large for a near-singular K), then eigh's own error
    scale = sandwich(L, rho, L @ rho @ L.mH)
    assert v["min_eigenvalue"] >= -(tol.rounding(dtype, n=2 * 16, scale=scale) + tol.eigh(dtype, 16))
    assert v["trace_error"] <= tol.rounding(real(dtype), n=16 + 1)  # 16 diagonal entries / tr


@CHEAP
@given(seed=SEEDS, dtype=st.sampled_from(DTYPES))
def test_measure_identity_and_scale(seed, dtype):
    g = gen(seed)
    rho = D.random_density((3,), 16, dtype=dtype, generator=g)
    eye = torch.eye(8, dtype=dtype).expand(3, 8, 8)
    # I ρ I is exact; symmetrising and dividing by the 16-term trace: 16 + 2 roundings
    atol = tol.rounding(dtype, n=16 + 2, scale=float(rho.abs().max()))
    torch.testing.assert_close(D.measure(rho, eye), rho, rtol=0, atol=atol)
    # renormalisation: K and c K give the same state; a pre-lifted 16x16 operator is accepted
    K = positive_operator(g, "full", dtype=dtype)
    L = D.lift(K)
    scale = sandwich(L, rho, L @ rho @ L.mH)  # 3K rounds once, then both sides' two products
    atol = tol.rounding(dtype, n=2 * (2 * 16 + 1), scale=scale)
    torch.testing.assert_close(D.measure(rho, 3.0 * K), D.measure(rho, K), rtol=0, atol=atol)
    # the same computation (measure lifts K itself): exact
    torch.testing.assert_close(D.measure(rho, D.lift(K)), D.measure(rho, K), rtol=0, atol=0)


def test_measure_explicit_formula_and_no_nan():
    g = gen(3)
    rho = D.random_density((), 16, generator=g)
    K = positive_operator(g, "full")
    L = torch.kron(K, torch.eye(2, dtype=K.dtype))
    M = L @ rho @ L.conj().T
    # the same products, then symmetrised and divided by the trace: 2 + 16 + 2 links
    atol = tol.rounding(C128, n=2 * 16 + 16 + 2, scale=sandwich(L, rho, M))
    torch.testing.assert_close(D.measure(rho, K), M / torch.trace(M), rtol=0, atol=atol)
    for dtype in DTYPES:  # an annihilating K gives zeros, not NaN
        out = D.measure(rho.to(dtype), torch.zeros(8, 8, dtype=dtype))
        assert torch.isfinite(out.real).all() and out.abs().max() == 0


def test_maximally_mixed():
    rho = D.maximally_mixed((2, 3), torch.complex64)
    assert rho.shape == (2, 3, 16, 16) and rho.dtype == torch.complex64
    torch.testing.assert_close(D.purity(rho), torch.full((2, 3), 1 / 16), rtol=0, atol=0)  # powers of 2
    # S = −16·(1/16)·log(1/16): the eigenvalues within eigh's error of 1/16, times
    # |1 + log λ| each, and 16 + 1 roundings of the sum and the log
    lam, logd = 1 / 16, math.log(16)
    atol = 16 * abs(1 - logd) * tol.eigh(torch.complex64, 16, norm=lam) + tol.rounding(torch.float32, n=17, scale=logd)
    torch.testing.assert_close(D.von_neumann_entropy(rho), torch.full((2, 3), logd), rtol=0, atol=atol)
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
    # off-diagonals are copies; a diagonal entry is shifted by 1/8 and back, the last one
    # recovered from a 7-term sum: 7 + 2 roundings of the largest entry
    atol = tol.rounding(real(dtype), n=7 + 2, scale=float(X.abs().max()) + 1)
    torch.testing.assert_close(D.from_features(f), X, rtol=0, atol=atol)
    g2 = torch.randn(4, 63, generator=g, dtype=f.dtype)  # and the other way round
    atol = tol.rounding(real(dtype), n=7 + 2, scale=7 * float(g2.abs().max()) + 1)
    torch.testing.assert_close(D.features(D.from_features(g2)), g2, rtol=0, atol=atol)


def test_features_order():
    g = gen(4)
    X = random_unit_trace_hermitian(g, 8)[0]
    f = D.features(X)
    assert f[0] == X[0, 1].real and f[6] == X[0, 7].real and f[7] == X[1, 2].real
    assert f[27] == X[6, 7].real
    assert f[28] == X[0, 1].imag and f[55] == X[6, 7].imag
    assert f[56] == X[0, 0].real - 1 / 8 and f[62] == X[6, 6].real - 1 / 8
    # the dropped last diagonal entry is recovered from the trace
    atol = tol.rounding(torch.float64, n=7 + 2, scale=float(X.abs().max()) + 1)  # as in the bijection
    torch.testing.assert_close(D.from_features(f)[7, 7].real, X[7, 7].real, rtol=0, atol=atol)


# --------------------------------------------------------------------------------------------
# invariants and distances


@CHEAP
@given(seed=SEEDS, rank=st.integers(1, 16))
def test_spectral_functionals(seed, rank):
    g = gen(seed)
    rho = D.random_density((), 16, rank=rank, generator=g)
    lam = np.linalg.eigvalsh(rho.numpy())[::-1]
    e = tol.eigh(C128, 16)  # one eigensolver's error, ‖ρ‖₂ ≤ 1 (numpy's OpenBLAS, torch's MKL)
    np.testing.assert_allclose(D.spectrum(rho).numpy(), lam, rtol=0, atol=2 * e)
    assert (D.spectrum(rho)[:-1] >= D.spectrum(rho)[1:]).all()
    # Σ|ρ_ij|² (256 complex terms) against Σλ² (2 Σλ|Δλ| ≤ 2·2e)
    purity = tol.rounding(C128, n=16 * 16 + 16) + 4 * e
    np.testing.assert_allclose(D.purity(rho).item(), (lam**2).sum(), rtol=0, atol=purity)
    cut = 2 * e  # eigenvalues at rounding level: the reference drops them, torch clamps at 0
    lam_pos = lam[lam > cut]
    # |ΔS| ≤ Σ|1 + log λ|·2e over the kept eigenvalues, and e|log e| for each dropped one
    entropy = float(np.abs(1 + np.log(lam_pos)).sum()) * 2 * e + 16 * cut * abs(math.log(cut))
    np.testing.assert_allclose(D.von_neumann_entropy(rho).item(), -(lam_pos * np.log(lam_pos)).sum(),
                               rtol=0, atol=entropy)
    if rank == 1:  # one eigenvalue 1 (log 1 = 0) and 15 at rounding level
        assert abs(D.von_neumann_entropy(rho).item()) <= 16 * cut * abs(math.log(cut)) + 2 * e
        assert abs(D.purity(rho).item() - 1) <= purity


@CHEAP
@given(seed=SEEDS)
def test_hs_distance(seed):
    g = gen(seed)
    a, b = D.random_density((3,), 16, generator=g), D.random_density((3,), 16, generator=g)
    diff = (a - b).numpy()
    ref = np.sqrt((np.abs(diff) ** 2).sum((-2, -1)))
    # a sum of 256 non-negative |·|² in any order, then a square root: relative γ each way
    rtol = tol.rounding(C128, n=16 * 16 + 1)
    np.testing.assert_allclose(D.hs_distance(a, b).numpy(), ref, rtol=rtol)
    np.testing.assert_allclose(D.hs_distance_sq(a, b).numpy(), ref**2, rtol=2 * rtol)  # squaring doubles it
    assert D.hs_distance(a, a).abs().max() == 0


def test_commutator_ratio():
    g = gen(5)
    H0 = D.random_hermitian((), 16, generator=g)
    # two length-16 products, each within γ‖H0‖_F‖H0²‖_F of exact (Frobenius, Higham §3.5)
    assert D.commutator_ratio(H0, H0 @ H0).item() <= 2 * tol.rounding(C128, n=16 + 2)  # commuting pair
    H1 = D.random_hermitian((), 16, generator=g)
    r = D.commutator_ratio(H0, H1).item()
    assert 0.3 < r <= math.sqrt(2)
    # 3·H0 and 0.01·H1 round once per entry; then the same chain: relative to r
    assert abs(D.commutator_ratio(3.0 * H0, 0.01 * H1).item() - r) <= tol.rounding(C128, n=2 * (16 + 2) + 2, scale=r)
    X = torch.tensor([[0, 1], [1, 0]], dtype=torch.complex128)
    Z = torch.tensor([[1, 0], [0, -1]], dtype=torch.complex128)
    # ||[X,Z]|| = 2 sqrt 2, ||X|| = ||Z|| = sqrt 2: exact products, three square roots and a division
    assert abs(D.commutator_ratio(X, Z).item() - math.sqrt(2)) <= tol.rounding(torch.float64, n=4, scale=math.sqrt(2))


def test_is_density_flags_each_violation():
    rho = D.random_density((), 4, generator=gen(6))
    assert D.is_density(rho)["ok"]
    skew = rho.clone()
    skew[0, 1] += 1e-3
    v = D.is_density(skew)
    # ρ_01 + 1e-3 − conj(ρ_10): two roundings of numbers up to |ρ_01| ≤ 1, relative to 1e-3
    assert not v["ok"] and v["hermiticity_error"] == pytest.approx(1e-3, rel=tol.rounding(torch.float64, n=2, scale=1e3))
    v = D.is_density(torch.diag(torch.tensor([1.2, -0.2, 0, 0], dtype=torch.complex128)))
    e = tol.eigh(C128, 4, norm=1.2)
    assert not v["ok"] and v["min_eigenvalue"] == pytest.approx(-0.2, rel=0, abs=e)
    assert v["trace_error"] <= tol.rounding(torch.float64, n=4, scale=1.2)
    v = D.is_density(2 * rho)
    assert not v["ok"] and v["trace_error"] == pytest.approx(1.0, rel=0, abs=tol.rounding(torch.float64, n=4 + 1, scale=2))


# --------------------------------------------------------------------------------------------
# Theorem S1 and Corollary S2


def theorem_tolerances(d: int) -> dict:
    """Complex128, unit-trace states (‖·‖₂ ≤ 1), unitaries from eigh's eigenvectors.

    eigh: one eigensolver's eigenvalue error; unitary: U* = V_σ V_ρ†, two eigenvector bases
    (each orthonormal to eigh's error) and one product; state: a conjugation U ρ U† (two
    products) of such a U; loss: ‖UρU† − σ‖²_F and Σ(λ − μ)², sums of d² squares (γ of the sum,
    ≤ 4) whose arguments X (‖X‖_F ≤ 2) carry entries within `state`, or spectra within 2·eigh:
    |Δ‖X‖²| ≤ 2‖X‖_F‖ΔX‖_F ≤ 4·d·max|ΔX|."""
    e = tol.eigh(C128, d)
    unitary = 2 * e + tol.rounding(C128, n=d)
    state = 2 * unitary + tol.rounding(C128, n=2 * d)
    loss = tol.rounding(torch.float64, n=d * d, scale=4) + 4 * d * max(state, 2 * e)
    return {"eigh": e, "unitary": unitary, "state": state, "loss": loss}


@CHEAP
@given(seed=SEEDS, d=st.sampled_from([2, 3, 4, 8, 16]), rank_rho=st.integers(1, 16), rank_sigma=st.integers(1, 16))
def test_closed_form_bounds_every_unitary_and_is_attained(seed, d, rank_rho, rank_sigma):
    g = gen(seed)
    rho = D.random_density((), d, rank=min(rank_rho, d), generator=g)
    sigma = D.random_density((), d, rank=min(rank_sigma, d), generator=g)
    bound = D.spectrum_mismatch(rho, sigma)
    U = D.random_unitary((32,), d, generator=g)
    losses = D.orbit_loss(U, rho, sigma)
    t = theorem_tolerances(d)
    assert (losses >= bound - t["loss"]).all()  # Corollary S1: no unitary beats the bound
    U_star = D.aligning_unitary(rho, sigma)
    torch.testing.assert_close(D.dagger(U_star) @ U_star, torch.eye(d, dtype=U_star.dtype), rtol=0, atol=t["unitary"])
    assert abs(D.orbit_loss(U_star, rho, sigma) - bound).item() <= t["loss"]  # the bound is attained
    aligned = D.conjugate(rho, U_star)  # sigma's eigenvectors, rho's eigenvalues
    torch.testing.assert_close(D.spectrum(aligned), D.spectrum(rho), rtol=0, atol=t["state"] + 2 * t["eigh"])
    torch.testing.assert_close(aligned @ sigma, sigma @ aligned, rtol=0, atol=2 * t["state"])
    # exact: the same two spectra, (λ − μ)² = (μ − λ)²
    assert D.spectrum_mismatch(rho, sigma).item() == D.spectrum_mismatch(sigma, rho).item()


@CHEAP
@given(seed=SEEDS, d=st.sampled_from([2, 4, 16]))
def test_orbit_projection_removes_the_floor(seed, d):
    g = gen(seed)
    rho, sigma = D.random_density((2,), d, generator=g), D.random_density((2,), d, generator=g)
    proj = D.orbit_projection(rho, sigma)
    t = theorem_tolerances(d)
    assert D.is_density(proj, atol=t["state"])["ok"]
    # eigenvalues within 2·eigh of ρ's: their squared mismatch below d·(2·eigh)²
    assert D.spectrum_mismatch(rho, proj).abs().max().item() <= d * (2 * t["eigh"]) ** 2
    U_star = D.aligning_unitary(rho, proj)
    assert D.orbit_loss(U_star, rho, proj).max().item() <= d * d * t["state"] ** 2
    # the projection keeps sigma's eigenvectors, is the nearest orbit point, and is U* rho U*^dagger
    torch.testing.assert_close(proj @ sigma, sigma @ proj, rtol=0, atol=2 * t["state"])
    torch.testing.assert_close(D.hs_distance_sq(proj, sigma), D.spectrum_mismatch(rho, sigma), rtol=0, atol=t["loss"])
    torch.testing.assert_close(proj, D.conjugate(rho, D.aligning_unitary(rho, sigma)), rtol=0, atol=2 * t["state"])


def test_random_unitary_is_haar_like():
    U = D.random_unitary((2000,), 2, generator=gen(7))
    # Householder QR's Q is orthonormal to γ of its d² operations, then a phase per column
    atol = tol.rounding(C128, n=2 * 2 + 2)
    torch.testing.assert_close(D.dagger(U) @ U, torch.eye(2, dtype=U.dtype).expand(2000, 2, 2), rtol=0, atol=atol)
    # Haar on U(2): |U_00|² is uniform on [0, 1] (E 1/2, std 1/√12) and U_00 is centred with
    # E|U_00|² = 1/2: sampling tolerances over 2000 draws, not rounding
    assert abs((U[:, 0, 0].abs() ** 2).mean().item() - 0.5) <= tol.sampling(12 ** -0.5, 2000)
    assert U[:, 0, 0].mean().abs().item() <= tol.sampling(0.5 ** 0.5, 2000)


# -- the eigh-based exponential of the training path ------------------------------------------
@pytest.mark.parametrize("c", [1.0, -1j, -0.3j])
def test_expm_hermitian_matches_matrix_exp_and_gradient(c):
    import scipy.linalg

    g = torch.Generator().manual_seed(5)
    H = D.random_hermitian((4,), 16, scale=0.7, dtype=torch.complex128, generator=g)
    H.requires_grad_(True)
    Y, R = D.expm_hermitian(H, c), torch.linalg.matrix_exp(c * H)
    norm = abs(c) * float(torch.linalg.matrix_norm(H.detach(), ord=2).max())
    # relative to ‖exp(cH)‖ (e^λmax for the real exponent c = 1, up to 1e2 here: an absolute
    # 1e-12 failed on MKL's COMPATIBLE branch)
    scale = float(torch.linalg.matrix_norm(R.detach(), ord=2).max())
    atol = tol.expm(C128, 16, norm, scale=scale) + tol.expm(C128, 16, norm, scale=scale, method="eigh")
    assert (Y - R).abs().max() <= atol
    S = scipy.linalg.expm(c * H[0].detach().numpy())
    assert abs(Y[0].detach().numpy() - S).max() <= atol
    W = torch.randn(4, 16, 16, dtype=torch.complex128, generator=g)
    g1, = torch.autograd.grad((Y * W).real.sum() + (Y.abs() ** 2).sum(), H)
    g2, = torch.autograd.grad((R * W).real.sum() + (R.abs() ** 2).sum(), H)
    # the gradient is exp's adjoint Fréchet derivative applied to G = W + 2Y: Daleckii–Krein
    # (eigh) against autograd through Padé, a forward and a backward chain, relative to |g|
    gscale = float(g2.abs().max())
    gtol = 2 * (tol.expm(C128, 16, norm, scale=gscale) + tol.expm(C128, 16, norm, scale=gscale, method="eigh"))
    assert (g1 - g2).abs().max() <= gtol


def test_expm_hermitian_gradient_at_degenerate_spectrum():
    lam = torch.tensor([1.0, 1.0, 2.0, 2.0], dtype=torch.float64)
    H = torch.diag_embed(lam).to(torch.complex128).requires_grad_(True)
    W = torch.randn(4, 4, dtype=torch.complex128, generator=torch.Generator().manual_seed(1))
    g1, = torch.autograd.grad((D.expm_hermitian(H, -1j) * W).real.sum(), H)
    g2, = torch.autograd.grad((torch.linalg.matrix_exp(-1j * H) * W).real.sum(), H)
    # degenerate λ take f'(λ) exactly (the gap is 0, not small): rounding only, as above
    gscale, norm = float(g2.abs().max()), 2.0
    assert (g1 - g2).abs().max() <= 2 * (tol.expm(C128, 4, norm, scale=gscale) + tol.expm(C128, 4, norm, scale=gscale, method="eigh"))
