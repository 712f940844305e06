"""The paper's open protocol choices as axes, and the universe (one reading of the paper) that
every experiment runs in.

The paper fixes the architecture's shapes and the budgets but not these (docs/protocol.md §9):

- `obs_phase`: where the observed steps fall against the context's end;
- `filter_tying`: whether the belief filter's between-observation step is the predictor's U(a);
- `probe`: the regression probe, standardised ridge (α = 1) or raw ridge with a
  cross-validated α (`RidgeCV`);
- `readout`: the indicator readout's feature scaling, standardised or raw;
- `vector_protocol`: the vector JEPAs' training recipe, the authors' recorded defaults or the
  one tuned by `uwm.experiments.lstm_tuning` on the validation seeds;
- `teacher_fed`: what the teacher-forced predictor is fed, the true actions or fresh random ones;
- `target_projection`: UWM-JEPA's training target, the EMA encoder's state as the paper
  defines it, or Corollary S2's orbit-projected target (ours: the paper proves it removes the
  unitary loss floor and never trains with it).

This module is the vocabulary only: the axes, the universe, and how a universe changes a
training config (`apply`, `recipe`). It reads no file and holds no state. The command that
runs an experiment resolves its universe once (`uwm.experiments.resolve`, `default_universe`)
and hands it down: to `experiments.base_config` (training axes) and to the probes
(`uwm.probes`, evaluation axes). The default universe is the package's reading: its values come
from the paper where the text decides, from a rule fixed before any run otherwise
(`DEFAULT_RULES`), applied on the validation seeds by `uwm.experiments.protocol_validation` and
`uwm.experiments.lstm_tuning`. `uwm.experiments.multiverse` runs the claims' experiments in the
other universes.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass, fields, replace

from .probes import PROBES, READOUTS

AXES = {
    "obs_phase": (0, 2),
    "filter_tying": ("none", "h0", "unitary"),
    "probe": PROBES,
    "readout": READOUTS,
    "vector_protocol": ("authors", "tuned"),
    "teacher_fed": ("true", "random"),
    "target_projection": ("none", "orbit"),
    "regime": ("default", "calibrated"),
}
"""Every axis and the values the multiverse tries (obs_phase 1 would observe t+K = 19, the
indicator's target step, so it is not a reading of the paper)."""

DEFAULT_RULES = {
    "obs_phase": "not a model choice: the plain reading of a stride counted from the context "
                 "start (step 0 observed), phase 0; mapped, never chosen by a score",
    "filter_tying": "the reading with the highest mean held-out probe R² of the context latent "
                    "for the hidden velocity (the collapse dashboard's probe, a collapsed seed "
                    "counting 0) on the validation seeds, at the default phase; a reading "
                    "replaces the untied one only if it is higher by more than 0.02",
    "probe": "the paper's text: 'a frozen linear probe'; standardised ridge (α = 1) as the "
             "package has always used, the raw cross-validated ridge mapped",
    "readout": "standardised, as the probes; the raw readout mapped",
    "vector_protocol": "the Optuna study's objective on the validation seeds (uwm.experiments.lstm_tuning): "
                       "tuned when its best trial beats the authors' recorded recipe, else authors",
    "teacher_fed": "the paper's text: teacher forcing feeds the true actions",
    "target_projection": "the paper's text: the target is the EMA encoder's latent h⁺; the "
                         "orbit-projected target is ours, mapped, never chosen by a score",
    "regime": "the package's reading of every UWM-JEPA setting (the other axes' defaults); the "
              "calibrated reading is the regime search's closest to the authors' recorded "
              "fingerprints (uwm.experiments.regime, validation seeds), mapped on the reporting "
              "seeds, never chosen: no rule committed before the search makes it a default",
}
"""How each default is chosen, fixed before any validation run (never 'reproduces the paper')."""

FILTER_TYING_MARGIN = 0.02
"""The improvement a tied reading needs over the untied one to become the default."""


@dataclass(frozen=True)
class Universe:
    """One reading of the paper: a value on every axis (`AXES`)."""

    obs_phase: int = 0
    """t ≡ obs_phase (mod 3) is observed (`EnvConfig.obs_phase`)"""
    filter_tying: str = "none"
    """none | h0 | unitary (`UWMConfig.filter_tying`)"""
    probe: str = "standardised"
    """standardised: StandardScaler + Ridge(α = 1) | raw_cv: RidgeCV on raw features"""
    readout: str = "standardised"
    """standardised | raw: the indicator's logistic readout with or without a scaler"""
    vector_protocol: str = "authors"
    """authors: the recorded defaults | tuned: `uwm.experiments.lstm_tuning`'s chosen recipe"""
    teacher_fed: str = "true"
    """true | random: the actions fed to a teacher-forced UWM-JEPA's predictor"""
    target_projection: str = "none"
    """none | orbit: UWM-JEPA's training target (`TrainConfig.target_projection`)"""
    regime: str = "default"
    """default | calibrated: UWM-JEPA's settings as the package reads the paper, or the regime
    search's reading (`uwm.experiments.regime`, its `chosen.reading`)"""
    protocol_rows: bool = True
    """whether experiments add their single-seed protocol rows (off outside the default
    universe: the multiverse maps the claims, not the investigations)"""
    vector_recipe: tuple = ()
    """the tuned vector recipe as (key, value) pairs, when `vector_protocol` is tuned: not an
    axis, but what that value means, read once from `lstm_tuning`'s data file by the command
    that resolves the universe (`uwm.experiments.resolve`)"""
    reading: tuple = ()
    """the calibrated reading as (key, value) pairs, when `regime` is calibrated: read once
    from the regime search (`uwm.experiments.resolve`, or the search itself)"""

    def __post_init__(self):
        for f, values in AXES.items():
            if getattr(self, f) not in values:
                raise ValueError(f"unknown {f} {getattr(self, f)!r}; choose one of "
                                 f"{', '.join(map(str, values))}")

    def with_resolved(self, vector_recipe: dict | None = None, reading: dict | None = None) -> "Universe":
        """This universe with what its tuned and calibrated values mean (sorted pairs: hashable);
        a meaning not given is kept."""
        def pairs(d, kept):
            return kept if d is None else tuple(sorted(d.items()))

        return replace(self, vector_recipe=pairs(vector_recipe, self.vector_recipe),
                       reading=pairs(reading, self.reading))

    def choices(self) -> dict:
        return {f: getattr(self, f) for f in AXES}

    def differs(self, other: "Universe") -> dict:
        return {f: v for f, v in self.choices().items() if getattr(other, f) != v}

    def label(self, default: "Universe") -> str:
        diff = self.differs(default)
        return "default" if not diff else ", ".join(f"{k}={v}" for k, v in diff.items())


VECTOR_JEPAS = ("lstm", "gru", "ortho", "mlp")


def recipe(model: str, universe: Universe) -> tuple[dict, dict]:
    """(TrainConfig, VectorConfig) defaults of `model` in this universe: the tuned recipe for a
    vector JEPA when the universe's vector protocol is `tuned`, else nothing. An experiment's
    own explicit settings (Table S2's learning rates, the action-free runs' weight decay) are
    applied after these, so they win (`experiments.base_config`)."""
    from .baselines import VectorConfig

    if model not in VECTOR_JEPAS or universe.vector_protocol != "tuned":
        return {}, {}
    if not universe.vector_recipe:
        raise ValueError("the universe vector_protocol=tuned has no recipe: resolve it first "
                         "(uwm.experiments.resolve reads lstm_tuning's chosen recipe)")
    vec_keys = {f.name for f in fields(VectorConfig)}
    r = dict(universe.vector_recipe)
    return ({k: v for k, v in r.items() if k not in vec_keys},
            {k: v for k, v in r.items() if k in vec_keys})


READING_UWM_KEYS = ("k_form", "k_init_scale", "k_strength", "head", "target_head", "feature_scale")
"""The keys of a regime reading that are `UWMConfig` fields; `probe` is an evaluation axis and
the rest (lr, τ and its schedule, weight decay, the regulariser and its weight, the loss's
normalisation) are `TrainConfig` fields."""

def apply_reading(cfg, r: dict):
    """UWM-JEPA run `cfg` with a regime reading's settings (its `probe` is not a training setting)."""
    top = {k: v for k, v in r.items() if k not in READING_UWM_KEYS and k != "probe"}
    return replace(cfg, uwm=replace(cfg.uwm, **{k: r[k] for k in READING_UWM_KEYS if k in r}), **top)


def apply(cfg, universe: Universe):
    """`cfg` (a TrainConfig) with the universe's environment and UWM-JEPA readings."""
    cfg = replace(cfg, env=replace(cfg.env, obs_phase=universe.obs_phase))
    if cfg.model == "uwm":
        if universe.regime == "calibrated":  # first: the universe's other axes still apply on top
            if not universe.reading:
                raise ValueError("the universe regime=calibrated has no reading: resolve it first "
                                 "(uwm.experiments.resolve reads the regime search's chosen reading)")
            cfg = apply_reading(cfg, dict(universe.reading))
        cfg = replace(cfg, uwm=replace(cfg.uwm, filter_tying=universe.filter_tying))
        if cfg.target == "teacher" and universe.teacher_fed == "random":
            cfg = replace(cfg, fed_actions="random")
        if universe.target_projection != "none":  # an explicit orbit run (notebook 08) keeps it
            cfg = replace(cfg, target_projection=universe.target_projection)
    return cfg


def with_recipe(cfg, overrides: dict):
    """`cfg` with a vector recipe applied on top (keys of `VectorConfig` go to cfg.vector)."""
    from .baselines import VectorConfig

    vec_keys = {f.name for f in fields(VectorConfig)}
    return replace(cfg, vector=replace(cfg.vector, **{k: v for k, v in overrides.items() if k in vec_keys}),
                   **{k: v for k, v in overrides.items() if k not in vec_keys})


def record(universe: Universe) -> dict:
    """The universe's choices, for a data file's config (what its values mean is in the files
    that chose them: lstm_tuning's recipe, the regime's reading)."""
    out = asdict(universe)
    del out["vector_recipe"], out["reading"]
    return {**out, "rules": DEFAULT_RULES}
