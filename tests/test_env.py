"""The spring: determinism, masking, counterfactual branching, the indicator task."""
import numpy as np
import pytest

from uwm import env as E

CFG = E.EnvConfig()


def test_same_seed_same_trajectories():
    a = E.trajectories(CFG, 16, 20, np.random.default_rng(3))
    b = E.trajectories(CFG, 16, 20, np.random.default_rng(3))
    assert np.array_equal(a.tokens, b.tokens) and np.array_equal(a.v, b.v)


def test_stride_three_masking_and_vocabulary():
    b = E.trajectories(CFG, 32, 20, np.random.default_rng(0))
    t = np.arange(20)
    assert (b.tokens[:, t % 3 != 0] == CFG.mask_token).all()
    assert (b.tokens[:, t % 3 == 0] < CFG.n_bins).all()
    assert CFG.vocab_size == 17


def test_passive_mode_has_zero_actions():
    b = E.trajectories(CFG, 4, 10, np.random.default_rng(0), passive=True)
    assert (E.ACTIONS[b.actions] == 0).all()


def test_counterfactual_keeps_past_and_follows_new_actions():
    rng = np.random.default_rng(0)
    t, k = CFG.t_now, CFG.horizon
    b = E.trajectories(CFG, 8, t + 1, rng)
    cf_a = E.sample_actions(rng, (8, k))
    cf = E.counterfactual(CFG, b, t, cf_a, None)
    assert np.array_equal(cf.tokens[:, : t + 1], b.tokens)
    assert np.array_equal(cf.actions[:, t : t + k], cf_a)
    x, v = b.x[:, t], b.v[:, t]
    for j in range(k):  # noise-free branch: replay by hand
        x, v = E.step(CFG, x, v, cf_a[:, j], None)
    assert np.allclose(cf.x[:, t + k], x) and np.allclose(cf.v[:, t + k], v)


def test_indicator_target_is_masked_and_labels_are_signs():
    ind = E.indicator_set(CFG, 200, np.random.default_rng(0))
    t, K = CFG.t_now, CFG.horizon
    assert (ind.context.tokens[:, t + K] == CFG.mask_token).all()
    assert np.array_equal(ind.labels, (ind.context.v[:, t + K] > 0).astype(int))
    assert 0.35 < ind.labels.mean() < 0.65


@pytest.mark.parametrize("kind", E.CONDITIONS)
def test_action_conditions(kind):
    rng = np.random.default_rng(0)
    a = E.sample_actions(rng, (50, 5))
    p = E.perturbed_actions(kind, a, rng)
    assert p.shape == a.shape and p.min() >= 0 and p.max() < E.N_ACTIONS
    if kind == "shuffled_time":
        assert np.array_equal(np.sort(p, 1), np.sort(a, 1))
    if kind == "shuffled_batch":
        assert sorted(map(tuple, p)) == sorted(map(tuple, a))
    if kind == "negated":
        assert np.array_equal(E.ACTIONS[p], -E.ACTIONS[a])
    if kind == "none":
        assert (E.ACTIONS[p] == 0).all()


def test_unknown_condition_is_rejected():
    with pytest.raises(ValueError, match="unknown action condition"):
        E.perturbed_actions("sideways", np.zeros((2, 5), int), np.random.default_rng(0))


def test_oracle_flips_labels_under_wrong_actions():
    from uwm.evaluate import oracle_flip_shares

    shares = oracle_flip_shares(CFG, n=1000)
    assert shares["wrong"] > 0.05  # the task needs the actions
    assert shares["negated"] > shares["shuffled_time"]


def test_observation_phase_moves_the_tokens():
    from uwm.env import EnvConfig, tokenize

    x = np.zeros((1, 15))
    for phase in (0, 2):
        cfg = EnvConfig(obs_phase=phase)
        seen = np.flatnonzero(tokenize(cfg, x)[0] != cfg.mask_token)
        assert list(seen) == list(range(phase, 15, 3))
        assert not cfg.observed(cfg.t_now + cfg.horizon)  # the indicator's step stays masked
    assert EnvConfig(obs_phase=2).observed(14) and not EnvConfig().observed(14)
    with pytest.raises(ValueError, match="obs_phase"):
        EnvConfig(obs_phase=3)
