"""The protocol axes: universes, how they reach a config, the validated defaults, the search."""
from dataclasses import replace

import pytest

from uwm import experiments as ex
from uwm import protocols, train
from uwm import runs as R
from uwm.experiments.lstm_tuning import compute as lstm_tuning
from uwm.experiments.multiverse import compute as multiverse


def test_a_universe_refuses_unknown_values():
    with pytest.raises(ValueError, match="filter_tying"):
        protocols.Universe(filter_tying="both")
    with pytest.raises(ValueError, match="obs_phase"):
        protocols.Universe(obs_phase=1)  # would observe the indicator's target step


def test_universe_reaches_the_config():
    prof = ex.get_profile("smoke")
    u = protocols.Universe(obs_phase=2, filter_tying="unitary", teacher_fed="random")
    teacher = ex.base_config(prof, u, model="uwm", target="teacher", seed=1)
    cf = ex.base_config(prof, u, model="uwm", target="counterfactual", seed=1)
    lstm = ex.base_config(prof, u, model="lstm", target="teacher", seed=1)
    assert teacher.env.obs_phase == 2 and teacher.uwm.filter_tying == "unitary"
    assert teacher.fed_actions == "random" and cf.fed_actions == "true"  # only the teacher target
    assert lstm.env.obs_phase == 2 and lstm.vector == train.TrainConfig().vector  # authors' recipe


def test_the_tuned_recipe_gives_way_to_an_experiments_own_settings():
    recipe = {"lr": 1e-3, "weight_decay": 1e-4, "regulariser": "ema_barlow", "head_norm": "layernorm"}
    prof = ex.get_profile("smoke")
    u = protocols.Universe(vector_protocol="tuned").with_resolved(recipe)
    plain = ex.base_config(prof, u, model="lstm", target="teacher", seed=1)
    table_s2 = ex.base_config(prof, u, model="lstm", target="counterfactual", seed=1, lr=3e-4)
    passive = ex.base_config(prof, u, model="gru", target="passive", seed=1, weight_decay=0.0)
    uwm = ex.base_config(prof, u, model="uwm", target="teacher", seed=1)
    assert (plain.lr, plain.weight_decay, plain.regulariser, plain.vector.head_norm) == (1e-3, 1e-4, "ema_barlow", "layernorm")
    assert table_s2.lr == 3e-4 and table_s2.regulariser == "ema_barlow"
    assert passive.weight_decay == 0.0 and passive.vector.head_norm == "layernorm"
    assert uwm.lr == train.default_lr("uwm") and uwm.regulariser == "ema_only"  # no recipe for UWM


READING = {"k_form": "weak", "k_init_scale": 0.01, "k_strength": 0.2, "head": "mlp", "target_head": "ema",
           "feature_scale": 1.0, "lr": 1.5e-4, "tau": 0.999, "tau_schedule": "cosine", "weight_decay": 1e-5,
           "regulariser": "ema_vicreg", "reg_weight": 0.05, "loss_norm": "l2", "probe": "raw_cv"}


def test_the_calibrated_universe_applies_the_reading_to_uwm_only():
    prof = ex.get_profile("smoke")
    u = protocols.Universe(regime="calibrated", obs_phase=2).with_resolved(reading=READING)
    passive = ex.base_config(prof, u, model="uwm", target="passive", seed=1, weight_decay=0.0)
    lstm = ex.base_config(prof, u, model="lstm", target="passive", seed=1)
    plain_lstm = ex.base_config(prof, protocols.Universe(obs_phase=2), model="lstm", target="passive", seed=1)
    assert (passive.uwm.k_form, passive.uwm.k_strength, passive.uwm.head, passive.uwm.target_head) == ("weak", 0.2, "mlp", "ema")
    assert (passive.lr, passive.tau, passive.weight_decay, passive.regulariser, passive.loss_norm) == \
        (1.5e-4, 0.999, 1e-5, "ema_vicreg", "l2")  # the reading wins over the experiment's own weight decay
    assert passive.env.obs_phase == 2  # the universe's other axes still apply
    assert lstm == plain_lstm  # the vector JEPAs are the default universe's


def test_the_calibrated_universe_needs_the_regime_search(tmp_path):
    u = protocols.Universe(regime="calibrated").with_resolved({"lr": 1e-3})  # no file needed for the recipe
    with pytest.raises(ValueError, match="regime.json is absent; run `make data-regime`"):
        ex.resolve(u, ex.get_profile("smoke"), tmp_path)
    with pytest.raises(ValueError, match="no reading: resolve it first"):  # never trained unresolved
        ex.base_config(ex.get_profile("smoke"), protocols.Universe(regime="calibrated"), model="uwm")
    with pytest.raises(ValueError, match="no recipe: resolve it first"):
        ex.base_config(ex.get_profile("smoke"), protocols.Universe(vector_protocol="tuned"), model="lstm")


def test_the_regime_universe_recomputes_the_multiverses_experiments():
    from uwm.experiments.regime import compute as regime
    assert regime.UNIVERSE_EXPERIMENTS == multiverse.EXPERIMENTS
    assert sorted(regime.UNIVERSE_EXPERIMENTS_LONGEST_FIRST) == sorted(regime.UNIVERSE_EXPERIMENTS)


def test_the_multiverse_tries_every_value_once_and_phase_by_tying_in_full():
    default = protocols.Universe(vector_protocol="tuned")
    worlds = multiverse.universes(default)
    assert len(worlds) == len(set(worlds)) and default not in worlds
    assert not any(w.protocol_rows for w in worlds)
    for axis, values in protocols.AXES.items():
        for v in values:
            if v != getattr(default, axis):
                assert (replace(default, protocol_rows=False, **{axis: v}) in worlds) == (axis not in multiverse.OWN_EXPERIMENT)
    pairs = {(w.obs_phase, w.filter_tying) for w in worlds if set(w.differs(default)) <= {"obs_phase", "filter_tying"}}
    assert pairs == {(p, t) for p in (0, 2) for t in ("none", "h0", "unitary")} - {(0, "none")}
    assert all(set(w.differs(default)) <= {"obs_phase", "filter_tying"} or len(w.differs(default)) == 1 for w in worlds)


def test_validation_never_runs_on_a_reporting_seed():
    with pytest.raises(ValueError, match="validation seeds"):
        lstm_tuning.compute(ex.get_profile("smoke"), [42, 9001], protocols.Universe(), R.Runner(), None)
    assert not set(ex.VALIDATION_SEEDS) & set(ex.REPORTING_SEEDS)
    assert ex.REPORTING_SEEDS[:5] == ex.PAPER_SEEDS_5 and len(ex.REPORTING_SEEDS) >= 10


def test_a_validation_experiment_runs_in_the_texts_reading(tmp_path):
    """A validation experiment decides the default universe, so it is handed the text's reading,
    never the default it decides (which would need its own file first)."""
    prof = ex.get_profile("smoke")
    for name in ex.VALIDATION:
        assert ex.universe_for(name, prof, tmp_path) == protocols.Universe()
    assert not list(tmp_path.iterdir())  # and nothing was run to find it


@pytest.mark.slow
def test_the_search_is_a_function_of_its_history(tmp_path, monkeypatch, smoke_validation):
    """One job or two, and a search stopped after two trials and started again, ask the same
    trials (the sampler is re-seeded from the trial number; the study lives in SQLite). The one-job
    search from scratch is the session's smoke validation (`uwm run lstm_tuning`, one job)."""
    import json

    monkeypatch.setitem(lstm_tuning.N_TRIALS, "smoke", 3)

    def search(cache, jobs):
        monkeypatch.setenv("UWM_RUNS", str(cache))
        return lstm_tuning.compute(ex.get_profile("smoke"), None, protocols.Universe(), R.Runner(jobs=jobs), None)

    one = json.loads((smoke_validation[0] / "lstm_tuning.json").read_text(encoding="utf-8"))
    assert one["config"]["n_trials"] == 3 and "--jobs" not in one["provenance"]["command"]  # one job
    two = search(tmp_path / "b", 2)
    monkeypatch.setitem(lstm_tuning.N_TRIALS, "smoke", 2)
    search(tmp_path / "c", 1)
    monkeypatch.setitem(lstm_tuning.N_TRIALS, "smoke", 3)
    resumed = search(tmp_path / "c", 1)
    params = lambda d: [t["params"] for t in d["trials"]]  # noqa: E731
    assert params(one) == params(two) == params(resumed)
    assert [t["value"] for t in one["trials"]] == [t["value"] for t in resumed["trials"]]
    assert one["trials"][0]["recipe"] == lstm_tuning.AUTHORS  # trial 0: the authors' recipe
    assert one["chosen"]["protocol"] in ("authors", "tuned")
