"""The ring walker: its forward filter against two independent references (every hidden path
enumerated; hmmlearn on the action-free case), normalisation, concentration and aliasing, and
determinism of sampling."""
import itertools

import numpy as np
import pytest

from uwm.testbeds import base
from uwm.testbeds import ring as R

CFG = R.RingConfig()
SMALL = R.RingConfig(colours=(2, 0, 1, 0, 1), moves=(-1, 0, 1, 2), slip=0.2, obs_noise=0.15, stride=2)
"""Five cells (5^6 paths for six steps), a move of two, masked steps: small enough to enumerate."""


def brute_force(cfg, tokens, actions):
    """p(s_t | o_≤t, a_<t) for every t of one sequence, by summing the joint probability of
    every hidden path of length t+1, and log p(o | a) of the whole sequence."""
    P, B = R.transitions(cfg), R.emissions(cfg)
    N, T = cfg.n_cells, len(tokens)
    out, loglik = np.zeros((T, N)), None
    for t in range(T):
        paths = np.array(list(itertools.product(range(N), repeat=t + 1)))  # (N^(t+1), t+1)
        w = np.full(len(paths), 1 / N)
        for j in range(t + 1):
            if j > 0:
                w = w * P[actions[j - 1], paths[:, j - 1], paths[:, j]]
            if tokens[j] != cfg.n_colours:  # masked steps carry no likelihood
                w = w * B[paths[:, j], tokens[j]]
        out[t] = np.bincount(paths[:, t], weights=w, minlength=N) / w.sum()
        loglik = np.log(w.sum())
    return out, loglik


def _small_batch(seed=0, n=3, T=6):
    return R.RingWalker(SMALL).sample(n, T, np.random.default_rng(seed))


def test_forward_matches_every_path_enumerated():
    ep = _small_batch()
    beliefs, loglik = R.forward(SMALL, ep.tokens, ep.actions)
    for i in range(ep.n):
        ref, ref_ll = brute_force(SMALL, ep.tokens[i], ep.actions[i])
        np.testing.assert_allclose(beliefs[i], ref, rtol=0, atol=1e-12)
        assert loglik[i] == pytest.approx(ref_ll, abs=1e-10)


def test_the_enumeration_catches_a_wrong_filter():
    """A filter that moves the walker backwards (the transposed transitions) differs from the
    enumeration, so the comparison above can fail."""
    ep = _small_batch()
    ref, _ = brute_force(SMALL, ep.tokens[0], ep.actions[0])
    P = R.transitions(SMALL)
    assert not np.allclose(P, np.swapaxes(P, 1, 2))
    broken = R.RingConfig(colours=SMALL.colours, moves=tuple(-m for m in SMALL.moves), slip=SMALL.slip,
                          obs_noise=SMALL.obs_noise, stride=SMALL.stride)  # P[a] transposed
    wrong, _ = R.forward(broken, ep.tokens[:1], ep.actions[:1])
    assert np.abs(wrong[0] - ref).max() > 1e-3


def test_forward_matches_hmmlearn_without_actions():
    """hmmlearn knows no actions: with one action throughout (here the move +1) the walker is a
    plain HMM, and on fully observed sequences the filtering belief at t is hmmlearn's posterior
    of the last step of the prefix o_0…o_t."""
    hmm = pytest.importorskip("hmmlearn.hmm")
    cfg = R.RingConfig(stride=1)
    tokens = R.RingWalker(cfg).sample(2, 12, np.random.default_rng(4)).tokens  # any colours will do
    actions = np.full_like(tokens, cfg.moves.index(1))
    model = hmm.CategoricalHMM(n_components=cfg.n_cells, n_features=cfg.n_colours, init_params="", params="")
    model.startprob_ = np.full(cfg.n_cells, 1 / cfg.n_cells)
    model.transmat_ = R.transitions(cfg)[cfg.moves.index(1)]
    model.emissionprob_ = R.emissions(cfg)
    beliefs, loglik = R.forward(cfg, tokens, actions)
    for i in range(len(tokens)):
        X = tokens[i][:, None]
        for t in range(tokens.shape[1]):
            np.testing.assert_allclose(beliefs[i, t], model.predict_proba(X[: t + 1])[-1], atol=1e-10)
        assert loglik[i] == pytest.approx(model.score(X), abs=1e-9)


def test_beliefs_are_distributions():
    ep = R.RingWalker().sample(64, 20, np.random.default_rng(1))
    b, _ = R.forward(CFG, ep.tokens, ep.actions)
    assert _is_distribution(b)
    assert not _is_distribution(b * 1.01) and not _is_distribution(b - 0.01)  # the check can fail
    post = R.RingWalker().posterior(ep.tokens, ep.actions)
    np.testing.assert_array_equal(post, b[:, -1])


def _is_distribution(b):
    return bool((b >= 0).all() and np.allclose(b.sum(-1), 1, rtol=0, atol=1e-12))


def test_the_transition_and_emission_rows_are_distributions():
    assert _is_distribution(R.transitions(CFG)) and _is_distribution(R.emissions(CFG))
    assert _is_distribution(R.transitions(R.RingConfig(colours=(0, 1), moves=(-1, 1), slip=0.5)))


def _stay(cfg, cell, T=10):
    """A walker that stays on `cell` and is seen clean on every step."""
    tokens = np.full((1, T), cfg.colours[cell])
    actions = np.full((1, T), cfg.moves.index(0))
    return R.forward(cfg, tokens, actions)[0][0, -1]


def test_the_belief_concentrates_on_the_landmark_and_not_on_an_aliased_colour():
    cfg = R.RingConfig(slip=0.0, obs_noise=0.05, stride=1)
    at_landmark = _stay(cfg, 0)
    assert at_landmark[0] > 0.99
    aliased = _stay(cfg, 1)  # colour 0: cells 1, 4, 7 and 10
    same = [c for c, k in enumerate(cfg.colours) if k == cfg.colours[1]]
    assert same == [1, 4, 7, 10]
    assert aliased[same].sum() > 0.99 and aliased.max() < 0.3
    np.testing.assert_allclose(aliased[same], 0.25, atol=1e-9)


def test_sampling_is_deterministic_for_a_seed():
    tb = R.RingWalker()
    a, b = tb.sample(8, 20, np.random.default_rng(7)), tb.sample(8, 20, np.random.default_rng(7))
    for f in ("tokens", "actions", "state", "observed"):
        np.testing.assert_array_equal(getattr(a, f), getattr(b, f))
    c = tb.sample(8, 20, np.random.default_rng(8))
    assert not np.array_equal(a.tokens, c.tokens)


def test_samples_follow_the_contract_and_the_chain():
    tb = R.RingWalker()
    ep = tb.sample(256, 20, np.random.default_rng(2))
    base.validate(tb, ep)
    s = ep.meta["position"]
    step = (s[:, 1:] - s[:, :-1] - np.asarray(CFG.moves)[ep.actions[:, :-1]]) % CFG.n_cells
    assert set(np.unique(step)) <= {CFG.n_cells - 1, 0, 1}  # a move lands at most one cell off
    slips = (step != 0).mean()
    assert 0.05 < slips < 0.15  # slip = 0.1
    seen = ep.observed
    clean = ep.tokens[seen] == np.asarray(CFG.colours)[s[seen]]
    assert 0.85 < clean.mean() < 0.97  # obs_noise 0.1 replaces a token, a quarter of them by itself


def test_config_and_input_checks():
    with pytest.raises(ValueError, match="colours"):
        R.RingConfig(colours=(0, 2, 0))
    with pytest.raises(ValueError, match="obs_phase"):
        R.RingConfig(obs_phase=3)
    with pytest.raises(ValueError, match="tokens"):
        R.forward(CFG, np.full((1, 3), CFG.n_colours + 1), np.zeros((1, 3), int))
    with pytest.raises(ValueError, match="colours"):
        R.RingWalker().tokenise(np.array([0, 4]))
    assert R.RingWalker().a0 == 1 and R.RingWalker(R.RingConfig(moves=(-1, 1))).a0 is None


def test_diagnostic_runs_and_returns_shares():
    d = R.diagnostic(n=200, seed=0)
    for k in ("class_balance", "majority_accuracy", "last_token_accuracy", "last_tokens_accuracy",
              "posterior_accuracy"):
        assert 0 <= d[k] <= 1, k
    assert d["n"] == 200
