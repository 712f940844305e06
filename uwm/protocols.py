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

An experiment reads the active universe through `experiments.base_config` (training axes) and
`uwm.probes` (evaluation axes). The default universe is the package's reading: its values
come from the paper where the text decides, from a rule fixed before any run otherwise
(`DEFAULT_RULES`), applied on the validation seeds by `uwm.experiments.protocol_validation`
and `uwm.experiments.lstm_tuning`. `uwm.experiments.multiverse` runs the claims' experiments in the other universes.
"""
from __future__ import annotations

import contextlib
import logging
from dataclasses import asdict, dataclass, fields, replace
from pathlib import Path

log = logging.getLogger(__name__)

AXES = {
    "obs_phase": (0, 2),
    "filter_tying": ("none", "h0", "unitary"),
    "probe": ("standardised", "raw_cv"),
    "readout": ("standardised", "raw"),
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
    "vector_protocol": "the Optuna study's objective on the validation seeds (uwm.lstm_tuning): "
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

    def __post_init__(self):
        for f, values in AXES.items():
            if getattr(self, f) not in values:
                raise ValueError(f"unknown {f} {getattr(self, f)!r}; choose one of "
                                 f"{', '.join(map(str, values))}")

    def choices(self) -> dict:
        return {f: getattr(self, f) for f in AXES}

    def differs(self, other: "Universe") -> dict:
        return {f: v for f, v in self.choices().items() if getattr(other, f) != v}

    def label(self, default: "Universe") -> str:
        diff = self.differs(default)
        return "default" if not diff else ", ".join(f"{k}={v}" for k, v in diff.items())


_ACTIVE: list = []
_DATA: list = []


def active(profile: str | None = None) -> Universe:
    """The universe experiments run in now (the default one when none is set)."""
    return _ACTIVE[-1] if _ACTIVE else default(profile)


@contextlib.contextmanager
def use(universe: Universe):
    _ACTIVE.append(universe)
    try:
        yield universe
    finally:
        _ACTIVE.pop()


@contextlib.contextmanager
def data_dir(path):
    """Where the validation results that fix the default universe are read and written."""
    _DATA.append(Path(path))
    try:
        yield
    finally:
        _DATA.pop()


def current_data_dir(profile: str = "paper") -> Path:
    """The folder of the validation files: the one set by `data_dir`, else the committed data/
    for the paper profile and build/smoke/data for any other (a smoke run never writes data/)."""
    from . import paths

    if _DATA:
        return _DATA[-1]
    return paths.DATA if profile == "paper" else paths.ROOT / "build" / "smoke" / "data"


def _validated(name: str, profile: str) -> dict:
    """The payload of validation experiment `name` in the current data folder, computed first
    if absent (so any experiment can start from an empty folder)."""
    from . import datafile, experiments

    folder = current_data_dir(profile)
    path = folder / f"{name}.json"
    if path.exists():
        data = datafile.load(name, folder)
        if data.get("profile") == profile:
            return data
        log.info("protocols: %s is of profile %s; validating for %s again",
                 path, data.get("profile"), profile)
    log.info("protocols: %s is not in %s yet; running it first", name, folder)
    experiments.run_experiment(name, profile, None, folder)
    return datafile.load(name, folder)


_DEFAULTS: dict = {}
_RESOLVING: set = set()


def default(profile: str | None = None) -> Universe:
    """The default universe: the validated choices of `uwm.experiments.protocol_validation`
    (filter tying) and `uwm.experiments.lstm_tuning` (vector protocol), the rest from the text (`DEFAULT_RULES`)."""
    from . import experiments

    if profile is None:
        profile = experiments.CURRENT_PROFILE[-1] if experiments.CURRENT_PROFILE else "paper"
    key = (str(current_data_dir(profile)), profile)
    if key not in _DEFAULTS:
        if key in _RESOLVING:  # a validation experiment asked for the universe it decides
            raise RuntimeError("a validation experiment must run inside an explicit universe "
                               "(protocols.use)")
        _RESOLVING.add(key)
        try:
            tying = _validated("protocol_validation", profile)["chosen"]["filter_tying"]
            vector = _validated("lstm_tuning", profile)["chosen"]["protocol"]
        finally:
            _RESOLVING.discard(key)
        _DEFAULTS[key] = Universe(filter_tying=tying, vector_protocol=vector)
    return _DEFAULTS[key]


def forget_defaults() -> None:
    """Drop the cached defaults (after a validation file was rewritten)."""
    _DEFAULTS.clear()


def vector_recipe(profile: str) -> dict:
    """The tuned vector protocol: TrainConfig and VectorConfig overrides (`lstm_tuning`)."""
    return _validated("lstm_tuning", profile)["chosen"]["overrides"]


VECTOR_JEPAS = ("lstm", "gru", "ortho", "mlp")


def recipe(model: str, universe: Universe, profile: str) -> tuple[dict, dict]:
    """(TrainConfig, VectorConfig) defaults of `model` in this universe: the tuned recipe for a
    vector JEPA when the universe's vector protocol is `tuned`, else nothing. An experiment's
    own explicit settings (Table S2's learning rates, the action-free runs' weight decay) are
    applied after these, so they win (`experiments.base_config`)."""
    from .baselines import VectorConfig

    if model not in VECTOR_JEPAS or universe.vector_protocol != "tuned":
        return {}, {}
    vec_keys = {f.name for f in fields(VectorConfig)}
    r = vector_recipe(profile)
    return ({k: v for k, v in r.items() if k not in vec_keys},
            {k: v for k, v in r.items() if k in vec_keys})


READING_UWM_KEYS = ("k_form", "k_init_scale", "k_strength", "head", "target_head", "feature_scale")
"""The keys of a regime reading that are `UWMConfig` fields; `probe` is an evaluation axis and
the rest (lr, τ and its schedule, weight decay, the regulariser and its weight, the loss's
normalisation) are `TrainConfig` fields."""

_READING: list = []


@contextlib.contextmanager
def reading(r: dict):
    """The calibrated reading a `regime=calibrated` universe applies, while the regime experiment
    that chose it is still running (its data file is written only at its end)."""
    _READING.append(dict(r))
    try:
        yield
    finally:
        _READING.pop()


def calibrated_reading(profile: str = "paper") -> dict:
    """The reading of the universe `regime=calibrated`: the one set by `reading`, else the regime
    experiment's `chosen.reading` in the current data folder."""
    from . import datafile

    if _READING:
        return _READING[-1]
    folder = current_data_dir(profile)
    if not (folder / "regime.json").exists():
        raise ValueError(f"the universe regime=calibrated needs the regime search's reading, and "
                         f"{datafile.display_path(folder / 'regime.json')} is absent; run `make data-regime` first")
    return datafile.load("regime", folder)["chosen"]["reading"]


def apply_reading(cfg, r: dict):
    """UWM-JEPA run `cfg` with a regime reading's settings (its `probe` is not a training setting)."""
    top = {k: v for k, v in r.items() if k not in READING_UWM_KEYS and k != "probe"}
    return replace(cfg, uwm=replace(cfg.uwm, **{k: r[k] for k in READING_UWM_KEYS if k in r}), **top)


def apply(cfg, universe: Universe):
    """`cfg` (a TrainConfig) with the universe's environment and UWM-JEPA readings."""
    cfg = replace(cfg, env=replace(cfg.env, obs_phase=universe.obs_phase))
    if cfg.model == "uwm":
        if universe.regime == "calibrated":  # first: the universe's other axes still apply on top
            from . import experiments
            profile = experiments.CURRENT_PROFILE[-1] if experiments.CURRENT_PROFILE else "paper"
            cfg = apply_reading(cfg, calibrated_reading(profile))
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


def record() -> dict:
    """The active universe, for a data file's config."""
    u = active()
    return {**asdict(u), "rules": DEFAULT_RULES}
