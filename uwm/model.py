"""UWM-JEPA: a density-matrix latent filtered by K(o) ⊗ I_env and rolled forward by U(a).

The model (protocol §2, paper §2 and §4):

- **Encoder E_θ** (a belief filter). Start at ρ = I/16. At an observed step,
  ρ ← (K(o) ⊗ I) ρ (K(o) ⊗ I)† / tr(·) with K(o) = exp(A_o), A_o Hermitian: positive by
  construction. Between steps the state moves by a unitary conjugation under the encoder's own
  action-conditioned generator. A masked step makes no measurement.
- **Predictor P_k**: U(a) = exp(−i(H0 + a·H1)Δt); the five U(a) are computed once per
  forward pass and gathered per sample per step; ρ̂_{t+k} = U(a_{t+k−1})…U(a_t) ρ_t (…)†.
- **Readout**: ρ_S = Tr_env ρ, its 63 real degrees of freedom (deviation from I/8, scaled),
  then the projection head g_φ.
- **Target**: an EMA copy E_ξ of the encoder; h⁺ = g_φ(Tr_env E_ξ(o≤t+k)) under stop-gradient.

Speed note: because ρ_0 ∝ I and every step is a sandwich M ρ M†, the filter state after T
steps is ρ_T = A A† / tr(A A†) with A = M_{T−1} ⋯ M_0. The encoder therefore multiplies one
16×16 matrix per step (a tree of batched products) instead of four; `tests/test_model.py`
checks this against the step-by-step filter of `uwm.density`.
"""
from __future__ import annotations

import copy
import functools
from dataclasses import dataclass

import torch
from torch import nn

from . import density as dm
from . import alphabet as alphabets
from .env import EnvConfig


@dataclass(frozen=True)
class UWMConfig:
    """UWM-JEPA shapes and initialisation (protocol §2; 'choose' items documented here)."""

    d_sys: int = 8
    """system dimension (fact)"""
    d_env: int = 2
    """environment dimension (fact)"""
    dt: float = 1.0
    """Δt in U = exp(−iHΔt); only H·Δt matters, so Δt = 1 (choose)"""
    k_init_scale: float = 0.5
    """std of the entries of A_o, K(o) = exp(A_o) (choose; protocol §8: 0.5 keeps the filter alive)"""
    k_form: str = "exp"
    """how K(o) is parametrised (choose; the regime search of protocol §11 maps it). exp: K(o) =
    exp(A_o), a measurement of any strength | weak: K(o) = exp(κ·A_o/√(1 + ‖A_o‖_F²)) with
    κ = `k_strength`, a weak measurement whose log-spectrum spans less than 2κ, so a single
    observation can purify the state only boundedly"""
    k_strength: float = 1.0
    """κ of the weak form (unused by exp)"""
    h0_init_scale: float = 0.01
    """std of the entries of H0 and of the encoder's generators (choose). Near-identity
    unitaries at initialisation: at 0.1 a random 16×16 generator turns the state by most of a
    radian per step and scrambled the filter in development runs, and training did not recover
    from it (notebook 05's `cf_large_init` protocol row trains at 0.1)"""
    h1_init_scale: float = 0.01
    """std of the entries of H1 (choose): equal to H0's, so ‖H1‖/‖H0‖ ≈ 1 at step 0; the
    ratio's curve is recorded, and notebook 05 varies this initialisation"""
    feature_scale: float = 8.0
    """the 63 features are d_sys·(ρ_S − I/8): trained states sit close to I/8 (choose)"""
    head_hidden: int = 64
    """hidden width of g_φ (choose; sets the parameter match with LSTM-JEPA-CF)"""
    head_out: int = 12
    """output width of g_φ, equal to the LSTM-JEPA's latent (choose)"""
    encoder_actions: bool = True
    """the encoder's between-observation unitary is action-conditioned (choose)"""
    filter_tying: str = "none"
    """what the belief filter's between-observation step shares with the predictor (choose; a
    protocol axis). none: the encoder has its own generators H0_enc + a·H1_enc | h0: the
    encoder's H0 is the predictor's H0 (its action term its own) | unitary: the encoder's step
    is the predictor's U(a) itself, a belief filter's "prediction step" in the strict sense.
    The paper calls the step a unitary conjugation and a prediction step without saying
    which; none is the default as the reading that assumes least, and no validation
    criterion chose otherwise (notebook 07 maps all three)"""
    head: str = "none"
    """g_φ: none (identity: the loss reads the 63 features) | mlp (63→head_hidden→head_out) |
    linear (63→head_out) | residual (63→63, identity at initialisation) (choose). Every
    learned head tried collapsed or diverged (the head maps both branches to a constant and
    the encoder stops learning: indicator at chance); see notebook 05's protocol notes"""
    target_head: str = "online"
    """online: h⁺ = sg[g_φ(·)] with the online φ, as the paper's formula reads | ema: the target
    branch uses an EMA copy of g_φ, BYOL-style (choose)"""
    dtype: str = "complex64"
    """complex dtype of the density matrices"""


def measurement_generators(A: torch.Tensor, cfg: UWMConfig) -> torch.Tensor:
    """log K(o) from the learned Hermitian A_o (…, 8, 8), per `UWMConfig.k_form`. The weak form
    divides by √(1 + ‖A_o‖²), which keeps the generator's norm below κ whatever A_o is."""
    if cfg.k_form == "exp":
        return A
    if cfg.k_form == "weak":
        norm = torch.linalg.matrix_norm(A)[..., None, None].to(A.real.dtype)
        return (cfg.k_strength / torch.sqrt(1 + norm.square())) * A
    raise ValueError(f"unknown k_form {cfg.k_form!r}; choose exp or weak")


def _trace(rho: torch.Tensor) -> torch.Tensor:
    """tr ρ as a (…, 1, 1) real tensor, ready to divide by."""
    return torch.diagonal(rho, dim1=-2, dim2=-1).sum(-1).real[..., None, None]


def chain(G: torch.Tensor) -> torch.Tensor:
    """Ordered product G[..., T−1, :, :] ⋯ G[..., 0, :, :] by a balanced tree of batched matmuls.

    No rescaling is needed: every factor has spectral norm ≤ 1 (unitaries, and K(o) normalised
    to largest eigenvalue 1), so products cannot overflow. Pairs are taken with `unbind` of a
    reshaped view and an odd last factor is split off and carried up a level: both have cheap
    backwards (a stack, a cat), where strided slices would zero-fill a gradient per level."""
    while G.shape[-3] > 1:
        n = G.shape[-3]
        rest = None
        if n % 2:
            G, rest = torch.split(G, [n - 1, 1], dim=-3)
        early, late = G.reshape(*G.shape[:-3], (n // 2), 2, *G.shape[-2:]).unbind(-3)
        G = late @ early  # later @ earlier
        if rest is not None:
            G = torch.cat([G, rest], -3)
    return G[..., 0, :, :]


def filter_factors(K, U, tokens, actions, mask_token: int, gather=None) -> torch.Tensor:
    """(…, B, T−1, 16, 16) factors M_j = U(a_j) K(o_j) of the filter for the steps j < T−1.

    A step masked in the whole batch has K = I, so its factor is U(a_j) alone: with the
    observation stride 3 this skips two thirds of the products. `gather(table, idx)` indexes
    the K and U tables (plain indexing by default; the ensemble engine passes a per-run
    gather for tables with a leading run axis)."""
    gather = gather or (lambda table, idx: table[idx])
    # steps j < T−1 that measure in at least one sequence; elsewhere K(o_j) = I
    seen = torch.nonzero((tokens[..., :-1] != mask_token).flatten(0, -2).any(0)).flatten()
    M = gather(U, actions)  # a fresh tensor: the observed steps are written into it in place
    if len(seen):
        M.index_copy_(-3, seen, M.index_select(-3, seen) @ gather(K, tokens[..., seen]))
    return M


def filter_state(K, U, tokens, actions, mask_token: int, gather=None) -> torch.Tensor:
    """ρ_T of the belief filter from ρ_0 = I/16: ρ_T ∝ A A† with A = K(o_{T−1}) M_{T−2} ⋯ M_0
    (the last step measures and does not move). Shapes as in `filter_factors`; the last
    factor is applied by its own product rather than appended (no copy of every factor)."""
    gather = gather or (lambda table, idx: table[idx])
    A = gather(K, tokens[..., -1])
    if tokens.shape[-1] > 1:
        A = A @ chain(filter_factors(K, U, tokens, actions, mask_token, gather))
    rho = A @ A.mH
    return rho / _trace(rho)  # ρ_0 = I/16 ⇒ ρ_T ∝ A A†


@functools.lru_cache(maxsize=None)
def readout_map(d_sys: int, d_env: int, dtype: torch.dtype) -> tuple[torch.Tensor, torch.Tensor]:
    """(2D², d_sys² − 1) matrix M and offset b with features(Tr_env ρ) = view_as_real(ρ)·M + b,
    built by applying `uwm.density`'s reference maps to every real coordinate of a D×D matrix
    (so it is exact by construction; `tests/test_model.py` checks it against them)."""
    D = d_sys * d_env
    cdtype = torch.complex128 if dtype == torch.float64 else torch.complex64
    zero = torch.zeros(1, D, D, dtype=cdtype)
    offset = dm.features(dm.partial_trace_env(zero, d_env))[0]  # the affine part (−1/d on the diagonal)
    basis = torch.view_as_complex(torch.eye(2 * D * D, dtype=dtype).reshape(-1, D, D, 2).contiguous())
    M = dm.features(dm.partial_trace_env(basis, d_env)) - offset
    return M.contiguous(), offset


class Generator(nn.Module):
    """A Hermitian d×d matrix from its d² real degrees of freedom (one tensor, `uwm.density`
    order: diagonal, then real and imaginary upper triangle)."""

    def __init__(self, d: int, scale: float, n: int | None = None):
        super().__init__()
        self.d = d
        self.theta = nn.Parameter(scale * torch.randn((d * d,) if n is None else (n, d * d)))

    def forward(self) -> torch.Tensor:
        return dm.hermitian_from_vector(self.theta, self.d)


class ActionUnitary(nn.Module):
    """U(a) = exp(−i(H0 + a·H1)Δt) for every action of the alphabet, computed once per call."""

    def __init__(self, d: int, h0_scale: float, h1_scale: float, dt: float, actions: bool = True,
                 values: tuple[float, ...] = alphabets.Alphabet.spring().actions):
        super().__init__()
        self.H0 = Generator(d, h0_scale)
        self.H1 = Generator(d, h1_scale) if actions else None
        self.dt = dt
        self.register_buffer("a", torch.tensor(values, dtype=torch.float32), persistent=False)

    def hamiltonians(self, h1_scale: float = 1.0) -> torch.Tensor:
        H0 = self.H0()
        if self.H1 is None:
            return H0.expand(len(self.a), *H0.shape)
        return H0 + (h1_scale * self.a)[:, None, None] * self.H1()  # (5, d, d)

    def forward(self, h1_scale: float = 1.0, exact: bool = True) -> torch.Tensor:
        """(5, d, d) unitaries. `exact`: `torch.linalg.matrix_exp` in complex128, rounded to
        complex64 (the paper's construction, for evaluation); otherwise the eigh-based
        exponential of `uwm.density.expm_hermitian` (training's fast path, same U to ~1e-7)."""
        if exact:
            return dm.unitary(self.hamiltonians(h1_scale), self.dt, upcast=True)
        return dm.expm_hermitian(self.hamiltonians(h1_scale), -1j * self.dt)

    def thetas(self) -> tuple[torch.Tensor, torch.Tensor]:
        """The real parameter vectors of H0 and H1 (zeros for H1 without an action term)."""
        t0 = self.H0.theta
        return t0, (self.H1.theta if self.H1 is not None else torch.zeros_like(t0))

    def ratio(self) -> float:
        """‖H1‖_F / ‖H0‖_F, the paper's action-term size."""
        if self.H1 is None:
            return 0.0
        with torch.no_grad():
            return float(torch.linalg.matrix_norm(self.H1()) / torch.linalg.matrix_norm(self.H0()))


class UWMEncoder(nn.Module):
    """E_θ: tokens (B, T) and actions (B, T−1) → ρ (B, 16, 16) Hermitian, PSD, tr = 1."""

    def __init__(self, cfg: UWMConfig, env: EnvConfig | alphabets.Alphabet):
        super().__init__()
        ab = alphabets.of(env)
        self.cfg, self.mask_token = cfg, ab.mask_token
        self.A = Generator(cfg.d_sys, cfg.k_init_scale, n=ab.n_bins)  # A_o, one per bin
        self.dyn = ActionUnitary(cfg.d_sys * cfg.d_env, cfg.h0_init_scale, cfg.h0_init_scale,
                                 cfg.dt, actions=cfg.encoder_actions, values=ab.actions)

    def measurement_ops(self) -> torch.Tensor:
        """(vocab, 16, 16): K(o) ⊗ I_env for each bin, and the identity for the mask token.

        K(o) = exp(A_o − λ_max(A_o)): the filter is invariant to the scale of K, so the shift
        (detached) changes nothing but bounds every product by 1."""
        return self.lift_measurements(dm.expm_hermitian(measurement_generators(self.A(), self.cfg),
                                                        shift=True))

    def lift_measurements(self, K: torch.Tensor) -> torch.Tensor:
        """(bins, 8, 8) K(o) → (vocab, 16, 16) K(o) ⊗ I_env, with the mask token's identity."""
        eye = torch.eye(self.cfg.d_sys, dtype=K.dtype, device=K.device)
        return dm.lift(torch.cat([K, eye[None]], 0), self.cfg.d_env)

    def ops(self, exact: bool = False) -> tuple[torch.Tensor, torch.Tensor]:
        """(K table (vocab, 16, 16), U table (5, 16, 16)): computed once per step."""
        return self.measurement_ops(), self.dyn(exact=exact)

    def step_ops(self, tokens, actions, ops=None) -> torch.Tensor:
        """(B, T−1, 16, 16): M_j = U(a_j) K(o_j) for j < T−1 (`filter_factors`)."""
        K, U = ops if ops is not None else self.ops()
        return filter_factors(K, U, tokens, actions, self.mask_token)

    def forward(self, tokens, actions, ops=None) -> torch.Tensor:
        K, U = ops if ops is not None else self.ops()
        return filter_state(K, U, tokens, actions, self.mask_token)

    def prefixes(self, tokens, actions, starts: list[int]) -> list[torch.Tensor]:
        """States E(o≤s) for every s in `starts`, by one sequential scan (evaluation)."""
        K, U = self.ops(exact=True)
        K, U = K[tokens], U[actions]
        out, A = {}, torch.eye(K.shape[-1], dtype=K.dtype, device=K.device).expand(K.shape[0], -1, -1)
        for j in range(max(starts) + 1):
            A = K[:, j] @ A  # after measuring o_j
            if j in starts:
                rho = A @ A.mH
                out[j] = rho / _trace(rho)
            if j < U.shape[1]:
                A = U[:, j] @ A
            A = A / torch.view_as_real(A).square().sum((-3, -2, -1)).sqrt()[:, None, None]
        return [out[s] for s in starts]


class Residual(nn.Module):
    """g(x) = x + W2 σ(W1 x + b1) + b2 with W2, b2 = 0 at initialisation."""

    def __init__(self, d: int, hidden: int):
        super().__init__()
        self.f = nn.Sequential(nn.Linear(d, hidden), nn.GELU(), nn.Linear(hidden, d))
        nn.init.zeros_(self.f[2].weight)
        nn.init.zeros_(self.f[2].bias)

    def forward(self, x):
        return x + self.f(x)


class UWMJEPA(nn.Module):
    """Online encoder, unitary predictor, reduced readout + g_φ, and the EMA target encoder."""

    kind = "uwm"

    def __init__(self, cfg: UWMConfig = UWMConfig(), env: EnvConfig | alphabets.Alphabet = EnvConfig()):
        super().__init__()
        if cfg.filter_tying not in ("none", "h0", "unitary"):
            raise ValueError(f"unknown filter_tying {cfg.filter_tying!r}; choose none, h0 or unitary")
        if cfg.filter_tying != "none" and not cfg.encoder_actions:
            raise ValueError("filter_tying needs the action-conditioned encoder (encoder_actions)")
        self.cfg = cfg
        self.encoder = UWMEncoder(cfg, env)
        self.predictor = ActionUnitary(cfg.d_sys * cfg.d_env, cfg.h0_init_scale,
                                       cfg.h1_init_scale, cfg.dt, values=alphabets.of(env).actions)
        # tying shares modules, so one parameter serves both places (and is counted once);
        # the EMA target encoder below then tracks the shared generators like its own
        if cfg.filter_tying == "unitary":
            self.encoder.dyn = self.predictor
        elif cfg.filter_tying == "h0":
            self.encoder.dyn.H0 = self.predictor.H0
        n_feat = cfg.d_sys**2 - 1  # 63 real degrees of freedom of ρ_S
        if cfg.head == "none":  # the loss reads the 63 features directly
            self.head = nn.Identity()
        elif cfg.head == "residual":  # identity at initialisation: x + W2 σ(W1 x), W2 = 0
            self.head = Residual(n_feat, cfg.head_hidden)
        elif cfg.head == "linear":
            self.head = nn.Linear(n_feat, cfg.head_out)
        else:
            self.head = nn.Sequential(nn.Linear(n_feat, cfg.head_hidden), nn.GELU(),
                                      nn.Linear(cfg.head_hidden, cfg.head_out))
        self.target_encoder = copy.deepcopy(self.encoder).requires_grad_(False)
        self.target_head = copy.deepcopy(self.head).requires_grad_(False) if cfg.target_head == "ema" else None
        self.latent_dim = n_feat

    # -- the JEPA interface shared with the vector baselines (uwm.baselines) ------------------
    def step_operators(self) -> dict:
        """Once per optimisation step: the K(o) and U_enc(a) tables of the online and of the
        target encoder, and the predictor's five U(a). All six 16×16 generators are built in one
        call and all fifteen U(a) come from one batched eigendecomposition (likewise the 2 × 16
        K(o)); the target's share gets no gradient (its parameters do not require one)."""
        enc, tgt = self.encoder, self.target_encoder
        dyns = (enc.dyn, self.predictor, tgt.dyn)
        d = self.predictor.H0.d
        theta = torch.stack([t for u in dyns for t in u.thetas()])  # (6, d²): H0, H1 per unitary
        H01 = dm.hermitian_from_vector(theta, d).reshape(len(dyns), 2, d, d)
        a = self.predictor.a.to(H01.real.dtype)[None, :, None, None]
        H = H01[:, :1] + a * H01[:, 1:]  # (3, 5, d, d): H0 + a·H1
        U = dm.expm_hermitian(H.reshape(-1, d, d), -1j * self.cfg.dt).split(len(self.predictor.a))
        A = dm.hermitian_from_vector(torch.cat([enc.A.theta, tgt.A.theta], 0), enc.A.d)
        K = dm.expm_hermitian(measurement_generators(A, self.cfg), shift=True).chunk(2)  # 2 × (bins, 8, 8)
        return {"encoder": (enc.lift_measurements(K[0]), U[0]), "predictor": U[1],
                "target": (tgt.lift_measurements(K[1].detach()), U[2].detach())}

    def encode(self, tokens, actions, target: bool = False, ops=None) -> torch.Tensor:
        if target:
            return self.target_encoder(tokens, actions, None if ops is None else ops["target"])
        return self.encoder(tokens, actions, None if ops is None else ops["encoder"])

    def predict(self, rho, actions, h1_scale: float = 1.0, ops=None) -> torch.Tensor:
        """P_k: roll ρ (B,16,16) forward under action indices (B, k)."""
        U = self.predictor(h1_scale) if ops is None else ops["predictor"]
        W = chain(U[actions])  # U(a_{t+k−1}) ⋯ U(a_t), gathered per sample per step
        return W @ rho @ W.mH

    def predict_steps(self, rho, actions, h1_scale: float = 1.0) -> list[torch.Tensor]:
        """[ρ̂_{t+1}, …, ρ̂_{t+k}] for evaluation at several horizons."""
        U = self.predictor(h1_scale)[actions]
        out = []
        for j in range(actions.shape[1]):
            rho = U[:, j] @ rho @ U[:, j].mH
            out.append(rho)
        return out

    def latent(self, rho) -> torch.Tensor:
        """(B, 63) real features of Tr_env ρ: what the probes and g_φ read. Partial trace and
        feature map are linear (affine), so they run as one real matmul (`readout_map`)."""
        M, offset = (t.to(rho.device) for t in readout_map(self.cfg.d_sys, self.cfg.d_env, rho.real.dtype))
        flat = torch.view_as_real(rho.resolve_conj()).reshape(*rho.shape[:-2], -1)
        return self.cfg.feature_scale * (flat @ M + offset)

    def project_online(self, rho) -> torch.Tensor:
        return self.head(self.latent(rho))

    def project_target(self, rho) -> torch.Tensor:
        with torch.no_grad():  # sg[g_φ(Tr_env E_ξ(o≤t+k))]: no gradient reaches the target
            return (self.target_head or self.head)(self.latent(rho))

    def target_modules(self):
        pairs = [(self.encoder, self.target_encoder)]
        return pairs + ([(self.head, self.target_head)] if self.target_head is not None else [])

    def action_ratio(self) -> float:
        return self.predictor.ratio()

    def commutator_ratio(self) -> float:
        """‖[H0, H1]‖/(‖H0‖‖H1‖), or 0 when H1 = 0 (a vanished action term commutes trivially;
        the ratio's 0/0 would otherwise be NaN, which JSON cannot hold)."""
        with torch.no_grad():
            H0, H1 = self.predictor.H0(), self.predictor.H1()
            if float(torch.linalg.matrix_norm(H1)) == 0.0:
                return 0.0
            return float(dm.commutator_ratio(H0, H1))
