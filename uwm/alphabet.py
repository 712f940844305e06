"""What a model reads of its environment: the token alphabet and the action alphabet.

A model never sees the simulator. It embeds tokens (UWM-JEPA: one measurement operator K(o) per
token; the vector JEPAs: one embedding row) and actions (UWM-JEPA: the value a in
U(a) = exp(−i(H0 + a·H1)Δt); the vector JEPAs: one embedding row per action index). So the
models are built from an `Alphabet`, and any testbed that names its alphabet (`uwm.testbeds`)
can train them. The spring's alphabet is built from `uwm.env` (17 tokens, the five actions
−2…2, the zero action first in time), so the spring's models are exactly what they were.
"""
from __future__ import annotations

from dataclasses import dataclass

from .env import A0, ACTIONS, EnvConfig


@dataclass(frozen=True)
class Alphabet:
    """Tokens and actions as the models see them."""

    n_tokens: int
    """observation tokens including the mask token, which is the last (``n_tokens − 1``)"""
    actions: tuple[float, ...]
    """the value a of each action index 0…n−1 (UWM-JEPA's U(a), the Lie predictor's rotation)"""
    a_pad: int
    """the action index read before the first step, where no action led in: the "do nothing"
    action where the environment has one, otherwise index 0 (a fixed convention)"""

    def __post_init__(self):
        if self.n_tokens < 2 or len(self.actions) < 1:
            raise ValueError("an alphabet needs at least one token besides the mask, and one action")
        if not 0 <= self.a_pad < len(self.actions):
            raise ValueError(f"a_pad must index one of the {len(self.actions)} actions, got {self.a_pad}")

    @property
    def n_bins(self) -> int:
        """Tokens that carry an observation (the mask token excluded)."""
        return self.n_tokens - 1

    @property
    def vocab_size(self) -> int:
        return self.n_tokens

    @property
    def mask_token(self) -> int:
        return self.n_tokens - 1

    @property
    def n_actions(self) -> int:
        return len(self.actions)

    @staticmethod
    def spring(env: EnvConfig = EnvConfig()) -> "Alphabet":
        """The spring's: `env.vocab_size` tokens, the actions −2…2, the zero action as padding."""
        return Alphabet(env.vocab_size, tuple(float(a) for a in ACTIONS), A0)


def of(env) -> Alphabet:
    """An `Alphabet` as is, or the spring's for an `EnvConfig` (the models' old argument)."""
    return env if isinstance(env, Alphabet) else Alphabet.spring(env)
