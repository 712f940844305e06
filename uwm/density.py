"""Density-matrix core: the objects and maps of the paper's latent space.

The latent of UWM-JEPA is a joint density matrix rho on H_sys (x) H_env with d_sys = 8,
d_env = 2, d_total = 16: Hermitian, positive semidefinite, unit trace. This module holds the
operations the encoder, predictor, readout, probes and the theorem check share:

- building blocks: ``hermitian``, ``hermitian_from_params``, ``hermitian_from_vector``,
  ``unitary`` (matrix_exp, used by the models) and ``unitary_eig`` (eigendecomposition, the
  reference it is tested against), ``lift`` (K -> K (x) I_env), ``partial_trace_env``;
- the filter and predictor steps: ``measure`` (sandwich by K(o) (x) I_env, renormalise) and
  ``conjugate`` (U rho U^dagger);
- readout and invariants: ``features`` (the 63 real degrees of freedom of rho_S), ``spectrum``,
  ``purity``, ``von_neumann_entropy``, ``hs_distance``, ``commutator_ratio``, ``is_density``;
- Theorem S1 / Corollary S2: ``spectrum_mismatch``, ``aligning_unitary``, ``orbit_projection``,
  ``orbit_loss``;
- random test objects: ``random_hermitian``, ``random_density``, ``random_unitary``.

Conventions (all functions):

- Matrices are torch tensors of shape (..., d, d); every leading dimension is a batch dimension.
- complex64 and complex128 both work; real outputs use the matching real dtype (float32 /
  float64). Nothing is silently promoted to double.
- Tensor-product index: the joint index is ``s * D_ENV + e`` (system index first), i.e.
  ``lift(K) == torch.kron(K, I_env)`` and ``rho.reshape(..., 8, 2, 8, 2)[..., s, e, t, f]``
  is ``<s e| rho |t f>``.
"""

from __future__ import annotations

import functools
import math

import torch

D_SYS = 8
"""dimension of the system factor H_sys (read by the loss and the probes)"""
D_ENV = 2
"""dimension of the environment factor H_env (traced out before the readout)"""
D_TOTAL = D_SYS * D_ENV
"""dimension of the joint space H_sys (x) H_env = 16"""

_COMPLEX_OF = {torch.float32: torch.complex64, torch.float64: torch.complex128}


# ---------------------------------------------------------------------------------------------
# small helpers


def _complex_dtype(dtype: torch.dtype) -> torch.dtype:
    """complex dtype matching a real or complex dtype (float32 -> complex64, ...)."""
    if dtype.is_complex:
        return dtype
    return _COMPLEX_OF.get(dtype, torch.complex64)


def _real_dtype(dtype: torch.dtype) -> torch.dtype:
    """real dtype matching a complex dtype (complex64 -> float32, ...)."""
    return torch.empty((), dtype=dtype).real.dtype


def dagger(A: torch.Tensor) -> torch.Tensor:
    """Conjugate transpose A^dagger of the last two dimensions. (..., m, n) -> (..., n, m)."""
    return A.conj().transpose(-2, -1)


def trace(A: torch.Tensor) -> torch.Tensor:
    """Trace of the last two dimensions. (..., d, d) -> (...), same dtype as A."""
    return torch.diagonal(A, dim1=-2, dim2=-1).sum(-1)


# ---------------------------------------------------------------------------------------------
# Hermitian generators and unitaries


def hermitian(A: torch.Tensor, B: torch.Tensor | None = None) -> torch.Tensor:
    """Hermitian part (M + M^dagger) / 2 of M = A (complex) or M = A + iB (real pair).

    **Arguments:**
    - A: (..., d, d), complex, or real when B is given (or real alone: a real symmetric result).
    - B: optional (..., d, d) real imaginary part.

    **Returns:** (..., d, d) complex Hermitian matrix (complex64 from float32/complex64 input,
    complex128 from float64/complex128).
    """
    if B is not None:
        if A.is_complex() or B.is_complex():
            raise TypeError("hermitian(A, B) takes a real pair; pass a complex A alone instead")
        M = torch.complex(A, B)
    else:
        M = A if A.is_complex() else A.to(_complex_dtype(A.dtype))
    return 0.5 * (M + dagger(M))


def hermitian_from_params(re: torch.Tensor, im: torch.Tensor) -> torch.Tensor:
    """Hermitian matrix sym(re) + i antisym(im) from two unconstrained real parameter tensors.

    This is how the models parametrise H0, H1 and the measurement generators A_o. Only the
    symmetric part of ``re`` and the antisymmetric part of ``im`` reach the output (d^2 of the
    2 d^2 numbers; the other half receives zero gradient). For an exact d^2-parameter
    parametrisation use ``hermitian_from_vector``.

    **Arguments:**
    - re: (..., d, d) real, float32 or float64.
    - im: (..., d, d) real, same dtype.

    **Returns:** (..., d, d) complex Hermitian, H = (re + re^T)/2 + i (im - im^T)/2.
    """
    return hermitian(re, im)


def hermitian_from_vector(theta: torch.Tensor, d: int) -> torch.Tensor:
    """Hermitian d x d matrix from exactly d^2 real numbers (no redundant parameters).

    Layout of the last dimension of ``theta`` (length d^2): the d diagonal entries, then the
    d(d-1)/2 real parts of the strict upper triangle (row-major, i < j), then their d(d-1)/2
    imaginary parts. The inverse is ``hermitian_to_vector``.

    Computed as two products with a constant 0/±1 basis (``_hermitian_basis``): each entry is
    one parameter plus exact zeros, so the values are those of scattering the parameters into
    place, but forward and backward are two small matmuls instead of an index-put chain
    (the training step builds several generators per step).

    **Arguments:**
    - theta: (..., d*d) real.
    - d: matrix size.

    **Returns:** (..., d, d) complex Hermitian.
    """
    if theta.shape[-1] != d * d:
        raise ValueError(f"expected last dimension {d * d}, got {theta.shape[-1]}")
    B_re, B_im = _hermitian_basis(d, theta.dtype, theta.device)
    shape = (*theta.shape[:-1], d, d)
    return torch.complex(theta @ B_re, theta @ B_im).reshape(shape)


@functools.lru_cache(maxsize=None)
def _hermitian_basis(d: int, dtype: torch.dtype, device) -> tuple[torch.Tensor, torch.Tensor]:
    """(d^2, d^2) real maps theta -> Re H, Im H (flattened row-major) of ``hermitian_from_vector``."""
    n_off = d * (d - 1) // 2
    iu = torch.triu_indices(d, d, offset=1)
    flat_u, flat_l = iu[0] * d + iu[1], iu[1] * d + iu[0]  # (i, j) and its mirror (j, i)
    B_re = torch.zeros(d * d, d * d, dtype=dtype, device=device)
    B_im = torch.zeros(d * d, d * d, dtype=dtype, device=device)
    k = torch.arange(d)
    B_re[k, k * d + k] = 1.0
    rows = torch.arange(n_off)
    B_re[d + rows, flat_u] = 1.0
    B_re[d + rows, flat_l] = 1.0
    B_im[d + n_off + rows, flat_u] = 1.0
    B_im[d + n_off + rows, flat_l] = -1.0
    return B_re, B_im


def hermitian_to_vector(H: torch.Tensor) -> torch.Tensor:
    """Inverse of ``hermitian_from_vector``: (..., d, d) Hermitian -> (..., d*d) real."""
    d = H.shape[-1]
    iu = torch.triu_indices(d, d, offset=1, device=H.device)
    upper = H[..., iu[0], iu[1]]
    return torch.cat([torch.diagonal(H, dim1=-2, dim2=-1).real, upper.real, upper.imag], dim=-1)


def _dt_like(dt, H: torch.Tensor) -> torch.Tensor | float:
    """Time step as a python float or a real tensor broadcast over H's batch dimensions."""
    if isinstance(dt, torch.Tensor):
        dt = dt.to(device=H.device, dtype=_real_dtype(H.dtype))
        return dt[..., None, None] if dt.ndim > 0 else dt
    return float(dt)


def unitary(H: torch.Tensor, dt=1.0, upcast: bool = True) -> torch.Tensor:
    """Predictor step U = exp(-i H dt) via ``torch.linalg.matrix_exp`` (differentiable).

    Why ``upcast``: complex64 ``matrix_exp`` (scaling and squaring) loses unitarity roughly in
    proportion to ||H dt||: we measured max |U^dagger U - I| = 1.2e-6 at ||H dt||_2 = 1 and
    3.5e-6 at 5, and a 30-step spectrum drift of 1e-5. With ``upcast=True`` (default) a
    complex64 H is exponentiated in complex128 and the result rounded back to complex64, which
    gives |U^dagger U - I| <= 2.4e-7 (float32 rounding) at any scale for a negligible cost at
    16 x 16; gradients flow through the casts. complex128 input is unaffected.

    **Arguments:**
    - H: (..., d, d) complex Hermitian generator.
    - dt: time step Delta t, a float or a real tensor of shape (...) (one step per batch entry).
    - upcast: exponentiate complex64 input in complex128 (see above).

    **Returns:** (..., d, d) unitary, dtype of H.
    """
    if upcast and H.dtype == torch.complex64:
        dt = dt.double() if isinstance(dt, torch.Tensor) else dt
        return unitary(H.to(torch.complex128), dt, upcast=False).to(torch.complex64)
    return torch.linalg.matrix_exp((-1j * _dt_like(dt, H)) * H)


def unitary_eig(H: torch.Tensor, dt=1.0) -> torch.Tensor:
    """Reference U = V diag(exp(-i lambda dt)) V^dagger from the eigendecomposition H = V diag(lambda) V^dagger.

    Used to test ``unitary`` (protocol §7 (docs/protocol.md): complex ``matrix_exp`` has had bugs). Only valid
    for Hermitian H; same arguments and shapes as ``unitary``.
    """
    lam, V = torch.linalg.eigh(H)  # (..., d) real ascending, (..., d, d) unitary
    dt = _dt_like(dt, H)
    if isinstance(dt, torch.Tensor) and dt.ndim > 0:
        dt = dt[..., 0]  # (..., 1): broadcast over the eigenvalue index
    phase = torch.exp((-1j * dt) * lam.to(H.dtype))  # (..., d)
    return (V * phase[..., None, :]) @ dagger(V)


class _ExpmHermitian(torch.autograd.Function):
    """exp(c·H) for Hermitian H and a complex scalar c, through eigh, with the Daleckii–Krein
    backward: for f(H) = V f(Λ) V†, ∂L/∂H = V (conj(Γ) ∘ (V† G V)) V† with
    Γ_ij = (f(λ_i) − f(λ_j)) / (λ_i − λ_j), and f'(λ) where the two are (nearly) equal. It never
    differentiates the eigenvectors themselves, so their phase freedom cannot upset it.

    With ``shift``, f(λ) = exp(c(λ − λ_max)): the exponential of H − λ_max I with λ_max treated
    as a constant (no gradient through it), from the same eigendecomposition."""

    @staticmethod
    def forward(ctx, H, c, shift):
        lam, V = torch.linalg.eigh(H)
        mu = lam - lam.amax(-1, keepdim=True) if shift else lam
        f = torch.exp(c * mu.to(H.dtype))  # (..., d)
        ctx.save_for_backward(lam, V, f)
        ctx.c = c
        return (V * f[..., None, :]) @ V.mH

    @staticmethod
    def backward(ctx, G):
        lam, V, f = ctx.saved_tensors
        c = ctx.c
        dl = lam[..., :, None] - lam[..., None, :]
        close = dl.abs() < 1e-6 * (1 + lam.abs().amax(-1, keepdim=True)[..., None])
        # f'(λ_i) = c·f(λ_i) where λ_i ≈ λ_j (the error is O(|λ_i − λ_j|) < 1e-6 relative)
        gamma = torch.where(close, c * f[..., :, None],
                            (f[..., :, None] - f[..., None, :]) / torch.where(close, 1.0, dl))
        return V @ (gamma.conj() * (V.mH @ G @ V)) @ V.mH, None, None


def expm_hermitian(H: torch.Tensor, c: complex = 1.0, shift: bool = False) -> torch.Tensor:
    """exp(c·H) of a Hermitian H (..., d, d) for a scalar c, via eigh (fast and exactly
    unitary for imaginary c). The models' training path uses it; it is tested against
    ``torch.linalg.matrix_exp`` and ``scipy.linalg.expm`` in ``tests/test_density.py``.

    ``shift=True`` returns exp(c·(H − λ_max(H) I)) with λ_max held constant in the gradient:
    for real c > 0 the largest eigenvalue of the result is 1 (the measurement operators' scale)."""
    return _ExpmHermitian.apply(H, complex(c), bool(shift))


def lift(K: torch.Tensor, d_env: int = D_ENV) -> torch.Tensor:
    """System operator to joint operator, K -> K (x) I_env (system index first).

    (K (x) I)[s*d_env + e, t*d_env + f] = K[s, t] * delta(e, f), the same as
    ``torch.kron(K, torch.eye(d_env))`` but batched.

    **Arguments:**
    - K: (..., d_sys, d_sys) any dtype.
    - d_env: environment dimension (default 2).

    **Returns:** (..., d_sys*d_env, d_sys*d_env), dtype of K.
    """
    d_sys = K.shape[-1]
    eye = torch.eye(d_env, dtype=K.dtype, device=K.device)  # (e, f)
    big = K[..., :, None, :, None] * eye[:, None, :]  # (..., s, e, t, f)
    return big.reshape(*K.shape[:-2], d_sys * d_env, d_sys * d_env)


def partial_trace_env(rho: torch.Tensor, d_env: int = D_ENV) -> torch.Tensor:
    """Reduced system state rho_S = Tr_env rho, rho_S[i, j] = sum_e rho[i*d_env + e, j*d_env + e].

    **Arguments:**
    - rho: (..., d_sys*d_env, d_sys*d_env) joint operator.
    - d_env: environment dimension (default 2).

    **Returns:** (..., d_sys, d_sys), dtype of rho.
    """
    d = rho.shape[-1]
    d_sys = d // d_env
    r = rho.reshape(*rho.shape[:-2], d_sys, d_env, d_sys, d_env)  # (..., s, e, t, f)
    return torch.einsum("...iaja->...ij", r)


# ---------------------------------------------------------------------------------------------
# filter and predictor steps


def maximally_mixed(batch_shape=(), dtype: torch.dtype = torch.complex64, d: int = D_TOTAL,
                    device=None) -> torch.Tensor:
    """Maximally mixed state I/d, the encoder's starting point. Returns (*batch_shape, d, d)."""
    eye = torch.eye(d, dtype=_complex_dtype(dtype), device=device) / d
    return eye.expand(*tuple(batch_shape), d, d).clone()


def measure(rho: torch.Tensor, K: torch.Tensor, d_env: int = D_ENV, eps: float | None = None) -> torch.Tensor:
    """Filter update rho -> L rho L^dagger / tr(L rho L^dagger) with L = K (x) I_env.

    The output is symmetrised, (M + M^dagger)/2, to remove rounding asymmetry, and the trace
    is floored at ``eps`` so a (near-)annihilating K gives a small matrix instead of NaN. The
    default floor is sqrt(finfo.tiny) of the real dtype (about 1e-19 in float32, 1e-154 in
    float64): far below any trace a useful update produces, far above underflow.

    **Arguments:**
    - rho: (..., D, D) density matrix, D = d_sys * d_env.
    - K: (..., d_sys, d_sys) positive system operator, lifted here; a (..., D, D) operator is
      used as it is (already lifted).
    - d_env: environment dimension (default 2).
    - eps: trace floor (default: see above).

    **Returns:** (..., D, D) density matrix: Hermitian, PSD, unit trace.
    """
    L = K if K.shape[-1] == rho.shape[-1] else lift(K, d_env)
    L = L.to(rho.dtype)
    M = L @ rho @ dagger(L)  # (..., D, D)
    M = 0.5 * (M + dagger(M))
    if eps is None:
        eps = math.sqrt(torch.finfo(_real_dtype(rho.dtype)).tiny)
    tr = trace(M).real.clamp_min(eps)  # (...,)
    return M / tr[..., None, None].to(M.dtype)


def conjugate(rho: torch.Tensor, U: torch.Tensor) -> torch.Tensor:
    """Unitary predictor step U rho U^dagger. (..., d, d), (..., d, d) -> (..., d, d)."""
    return U @ rho @ dagger(U)


# ---------------------------------------------------------------------------------------------
# readout features


def features(rho_s: torch.Tensor) -> torch.Tensor:
    """The 63 real degrees of freedom of a Hermitian unit-trace 8 x 8 matrix, centred at I/8.

    Trained states sit very close to the maximally mixed state, so the features are the entries
    of the deviation Delta = rho_S - I/d (not of rho_S itself), in this exact order:

    1. ``[0 : n_off]``: Re Delta[i, j] for the strict upper triangle, row-major (i < j):
       (0,1), (0,2), ..., (0,7), (1,2), ..., (6,7); n_off = d(d-1)/2 = 28;
    2. ``[n_off : 2 n_off]``: Im Delta[i, j] in the same order (28);
    3. ``[2 n_off : 2 n_off + d - 1]``: Delta[i, i] = rho_S[i, i] - 1/d for i = 0..d-2 (7);
       the last diagonal entry is fixed by tr rho_S = 1 and dropped.

    Entries are unscaled (off-diagonals are not multiplied by sqrt 2), so the features are not
    an isometry of the Hilbert-Schmidt norm; probes standardise them anyway. ``from_features``
    is the inverse on unit-trace Hermitian matrices.

    **Arguments:**
    - rho_s: (..., d, d) complex Hermitian with unit trace (d = 8 in the model; any d works).

    **Returns:** (..., d*d - 1) real (float32 from complex64, float64 from complex128).
    """
    d = rho_s.shape[-1]
    iu = torch.triu_indices(d, d, offset=1, device=rho_s.device)
    upper = rho_s[..., iu[0], iu[1]]  # off-diagonal: centring does not change it
    diag = torch.diagonal(rho_s, dim1=-2, dim2=-1).real[..., : d - 1] - 1.0 / d
    return torch.cat([upper.real, upper.imag, diag], dim=-1)


def from_features(f: torch.Tensor, d: int = D_SYS) -> torch.Tensor:
    """Inverse of ``features``: (..., d*d - 1) real -> (..., d, d) complex Hermitian, unit trace."""
    n_off = d * (d - 1) // 2
    if f.shape[-1] != d * d - 1:
        raise ValueError(f"expected last dimension {d * d - 1}, got {f.shape[-1]}")
    re, im, diag = f[..., :n_off], f[..., n_off : 2 * n_off], f[..., 2 * n_off :]
    last = -diag.sum(-1, keepdim=True)  # deviations sum to zero: tr Delta = 0
    full_diag = torch.cat([diag, last], dim=-1) + 1.0 / d
    iu = torch.triu_indices(d, d, offset=1, device=f.device)
    upper = torch.zeros(*f.shape[:-1], d, d, dtype=_complex_dtype(f.dtype), device=f.device)
    upper[..., iu[0], iu[1]] = torch.complex(re, im)
    return upper + dagger(upper) + torch.diag_embed(full_diag).to(upper.dtype)


# ---------------------------------------------------------------------------------------------
# spectral invariants and distances


def spectrum(rho: torch.Tensor) -> torch.Tensor:
    """Sorted eigenvalues lambda_down(rho), descending. (..., d, d) Hermitian -> (..., d) real."""
    return torch.linalg.eigvalsh(rho).flip(-1)


def purity(rho: torch.Tensor) -> torch.Tensor:
    """Purity tr(rho^2) of a Hermitian rho (= sum |rho_ij|^2). (..., d, d) -> (...) real."""
    return (rho.abs() ** 2).sum((-2, -1))


def von_neumann_entropy(rho: torch.Tensor) -> torch.Tensor:
    """Von Neumann entropy S = -sum lambda log lambda (natural log, nats).

    Eigenvalues are clamped at 0 (rounding can make them slightly negative) and 0 log 0 = 0.
    (..., d, d) -> (...) real; log d for the maximally mixed state, 0 for a pure state.
    """
    lam = torch.linalg.eigvalsh(rho).clamp_min(0.0)
    safe = torch.where(lam > 0, lam, torch.ones_like(lam))
    return -(lam * torch.log(safe)).sum(-1)


def hs_distance_sq(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """Squared Hilbert-Schmidt (Frobenius) distance ||a - b||_F^2. (..., d, d) x2 -> (...) real."""
    return ((a - b).abs() ** 2).sum((-2, -1))


def hs_distance(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """Hilbert-Schmidt (Frobenius) distance ||a - b||_F, NOT squared. (..., d, d) x2 -> (...) real."""
    return torch.linalg.matrix_norm(a - b, ord="fro")


def commutator_ratio(H0: torch.Tensor, H1: torch.Tensor) -> torch.Tensor:
    """Normalised commutator ||[H0, H1]||_F / (||H0||_F ||H1||_F). (..., d, d) x2 -> (...) real.

    0 when the action term commutes with the drift (actions only reparametrise time along the
    same orbit direction); at most sqrt(2) by the Boettcher-Wenzel inequality.
    """
    C = H0 @ H1 - H1 @ H0
    norm = torch.linalg.matrix_norm
    return norm(C, ord="fro") / (norm(H0, ord="fro") * norm(H1, ord="fro"))


def is_density(rho: torch.Tensor, atol: float = 1e-6) -> dict:
    """How far rho is from being a density matrix, worst case over the batch.

    **Returns:** dict of python floats ``hermiticity_error`` = max |rho - rho^dagger|,
    ``min_eigenvalue`` = smallest eigenvalue of the Hermitian part, ``trace_error`` =
    max |tr rho - 1|, and ``ok`` = all three within ``atol`` (min eigenvalue >= -atol).
    """
    herm = (rho - dagger(rho)).abs().amax().item() if rho.numel() else 0.0
    min_eig = torch.linalg.eigvalsh(0.5 * (rho + dagger(rho))).amin().item()
    tr_err = (trace(rho) - 1).abs().amax().item()
    return {
        "hermiticity_error": herm,
        "min_eigenvalue": min_eig,
        "trace_error": tr_err,
        "ok": bool(herm <= atol and min_eig >= -atol and tr_err <= atol),
    }


# ---------------------------------------------------------------------------------------------
# Theorem S1 and Corollary S2


def orbit_loss(U: torch.Tensor, rho: torch.Tensor, sigma: torch.Tensor) -> torch.Tensor:
    """Full-state matching loss ||U rho U^dagger - sigma||_F^2 (eq. S1). Shapes broadcast -> (...)."""
    return hs_distance_sq(conjugate(rho, U), sigma)


def spectrum_mismatch(rho: torch.Tensor, sigma: torch.Tensor) -> torch.Tensor:
    """Theorem S1's closed form ||lambda_down(rho) - lambda_down(sigma)||_2^2 = min_U ||U rho U^dagger - sigma||_F^2.

    (..., d, d) Hermitian x2 -> (...) real.
    """
    return ((spectrum(rho) - spectrum(sigma)) ** 2).sum(-1)


def aligning_unitary(rho: torch.Tensor, sigma: torch.Tensor) -> torch.Tensor:
    """A minimiser U* of Theorem S1: maps a sorted eigenbasis of rho onto that of sigma.

    With rho = V_rho diag(lambda) V_rho^dagger and sigma = V_sigma diag(mu) V_sigma^dagger, both
    sorted in the same order, U* = V_sigma V_rho^dagger, so U* rho U*^dagger = V_sigma diag(lambda)
    V_sigma^dagger has sigma's eigenvectors and rho's eigenvalues. Not unique when a spectrum is
    degenerate (any choice inside a degenerate eigenspace is optimal).

    (..., d, d) Hermitian x2 -> (..., d, d) unitary.
    """
    _, V_rho = torch.linalg.eigh(rho)
    _, V_sigma = torch.linalg.eigh(sigma)
    return V_sigma @ dagger(V_rho)


def orbit_projection(rho_t: torch.Tensor, sigma: torch.Tensor) -> torch.Tensor:
    """Corollary S2's orbit-projected target V_+ Lambda_t V_+^dagger.

    Keeps the eigenvectors V_+ of the target sigma = V_+ Lambda_+ V_+^dagger and replaces its
    spectrum by the (same-order sorted) spectrum Lambda_t of rho_t; the result lies on rho_t's
    unitary orbit, so ``spectrum_mismatch(rho_t, orbit_projection(rho_t, sigma)) == 0``. It is
    also the point of that orbit nearest to sigma (= U* rho_t U*^dagger).

    (..., d, d) Hermitian x2 -> (..., d, d) Hermitian.
    """
    lam_t = torch.linalg.eigvalsh(rho_t)  # ascending, matches eigh's order below
    _, V_plus = torch.linalg.eigh(sigma)
    return (V_plus * lam_t.to(V_plus.dtype)[..., None, :]) @ dagger(V_plus)


# ---------------------------------------------------------------------------------------------
# random test objects (deterministic from a torch.Generator)


def random_hermitian(batch_shape, d: int, scale: float = 1.0, dtype: torch.dtype = torch.complex128,
                     generator: torch.Generator | None = None) -> torch.Tensor:
    """GUE-like random Hermitian matrices with entries of size ~scale. Returns (*batch_shape, d, d)."""
    rdt = _real_dtype(_complex_dtype(dtype))
    shape = (*tuple(batch_shape), d, d)
    re = torch.randn(shape, generator=generator, dtype=rdt)
    im = torch.randn(shape, generator=generator, dtype=rdt)
    return (scale / math.sqrt(2)) * hermitian(re, im)


def random_density(batch_shape, d: int, rank: int | None = None, dtype: torch.dtype = torch.complex128,
                   generator: torch.Generator | None = None) -> torch.Tensor:
    """Random density matrices G G^dagger / tr(G G^dagger) with G a d x rank Ginibre matrix.

    rank = d (default) gives full-rank (Hilbert-Schmidt-distributed) states, rank < d
    rank-deficient ones, rank = 1 pure states. Returns (*batch_shape, d, d).
    """
    rank = d if rank is None else rank
    rdt = _real_dtype(_complex_dtype(dtype))
    shape = (*tuple(batch_shape), d, rank)
    G = torch.complex(torch.randn(shape, generator=generator, dtype=rdt),
                      torch.randn(shape, generator=generator, dtype=rdt))
    M = G @ dagger(G)
    M = 0.5 * (M + dagger(M))
    return M / trace(M).real[..., None, None].to(M.dtype)


def random_unitary(batch_shape, d: int, dtype: torch.dtype = torch.complex128,
                   generator: torch.Generator | None = None) -> torch.Tensor:
    """Haar-random unitaries (QR of a Ginibre matrix with the phase fix of Mezzadri 2007)."""
    rdt = _real_dtype(_complex_dtype(dtype))
    shape = (*tuple(batch_shape), d, d)
    Z = torch.complex(torch.randn(shape, generator=generator, dtype=rdt),
                      torch.randn(shape, generator=generator, dtype=rdt))
    Q, R = torch.linalg.qr(Z)
    ph = torch.diagonal(R, dim1=-2, dim2=-1)
    ph = ph / ph.abs()
    return Q * ph[..., None, :]
