"""uwm.alphabet: what the models read of an environment, and the spring's alphabet unchanged."""
import numpy as np
import pytest
import torch

from uwm import alphabet as A
from uwm import env as E
from uwm import provenance, testbeds
from uwm import train as T
from uwm.baselines import VectorConfig, VectorJEPA
from uwm.model import UWMConfig, UWMJEPA


def test_the_springs_alphabet_is_uwm_envs():
    ab = A.Alphabet.spring(E.EnvConfig())
    assert (ab.n_tokens, ab.mask_token, ab.n_bins) == (E.EnvConfig().vocab_size, E.EnvConfig().mask_token,
                                                        E.EnvConfig().n_bins)
    assert ab.actions == tuple(float(a) for a in E.ACTIONS) and ab.a_pad == E.A0
    assert A.of(E.EnvConfig(n_bins=8)).n_tokens == 9  # the spring's bins are a field of its config
    assert A.of(ab) is ab


@pytest.mark.parametrize("build", [lambda e: UWMJEPA(UWMConfig(), e), lambda e: VectorJEPA(VectorConfig(), e),
                                   lambda e: VectorJEPA(VectorConfig(predictor="lie"), e)])
def test_a_model_from_the_springs_alphabet_is_the_model_from_its_config(build):
    """The old argument (an EnvConfig) and the alphabet build the same parameters and outputs."""
    models = []
    for arg in (E.EnvConfig(), A.Alphabet.spring()):
        provenance.set_determinism(3, 1)
        models.append(build(arg))
    a, b = (m.state_dict() for m in models)
    assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)
    rng = np.random.default_rng(0)
    batch = E.trajectories(E.EnvConfig(), 4, 15, rng)
    tok, act = torch.from_numpy(batch.tokens), torch.from_numpy(batch.actions[:, :14])
    outs = [m.latent(m.encode(tok, act)) for m in models]
    assert torch.equal(outs[0], outs[1])


@pytest.mark.parametrize("name", ["ring", "cartpole", "pendulum"])
def test_a_testbeds_models_have_its_alphabet(name):
    tb = testbeds.get(name)
    ab = tb.alphabet
    assert ab.n_tokens == tb.n_tokens and ab.mask_token == tb.mask_token and ab.n_actions == tb.n_actions
    uwm = T.build_model(T.TrainConfig(model="uwm", testbed=name))
    assert uwm.encoder.measurement_ops().shape[0] == tb.n_tokens
    assert uwm.predictor.a.tolist() == list(ab.actions)
    assert uwm.encoder.dyn(exact=True).shape[0] == tb.n_actions
    lstm = T.build_model(T.TrainConfig(model="lstm", testbed=name))
    assert lstm.encoder.obs.num_embeddings == tb.n_tokens and lstm.encoder.act.num_embeddings == tb.n_actions
    assert lstm.encoder.a_pad == (tb.a0 if tb.a0 is not None else 0)


def test_bad_alphabets_and_testbed_configs_are_refused():
    with pytest.raises(ValueError, match="a_pad"):
        A.Alphabet(5, (-1.0, 1.0), 2)
    with pytest.raises(ValueError, match="at least one token"):
        A.Alphabet(1, (0.0,), 0)
    with pytest.raises(ValueError, match="unknown testbed 'moon'"):
        T.TrainConfig(testbed="moon")
    with pytest.raises(ValueError, match="supervised control trains on the spring"):
        T.TrainConfig(model="supervised", target="label", testbed="ring")
    with pytest.raises(ValueError, match="counterfactual or teacher"):
        T.TrainConfig(target="passive", testbed="ring")


@pytest.mark.parametrize("target", ["teacher", "counterfactual"])
def test_a_testbeds_training_batches_come_from_it(target):
    cfg = T.TrainConfig(testbed="ring", target=target, batch=4)
    ctx_tok, ctx_act, fed, tgt_tok, tgt_act = T.jepa_batch(cfg, np.random.default_rng(0))
    t, k = cfg.env.t_now, cfg.horizon
    tb = testbeds.get("ring")
    assert ctx_tok.shape == (4, t + 1) and tgt_tok.shape == (4, t + k + 1) and fed.shape == (4, k)
    assert int(tgt_tok.max()) < tb.n_tokens and int(fed.max()) < tb.n_actions
    assert torch.equal(tgt_tok[:, : t + 1], ctx_tok)  # the target extends the context
    observed = tb.observed(np.arange(t + k + 1))
    assert bool((tgt_tok[:, ~observed] == tb.mask_token).all())
    assert torch.equal(tgt_act[:, t : t + k], fed)  # the predictor is fed what produced the target
