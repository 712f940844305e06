"""Testbeds: partially observed environments that the paper's protocol can run on.

`base` says what a testbed provides (the `Testbed` protocol, the `Episodes` it samples, the
fixed tokenisation rule and the leakage diagnostic); `spring` wraps the package's own simulator
(`uwm.env`, unchanged); `ring` is a hidden Markov chain whose belief is exact (the forward
algorithm); `popgym_envs` wraps POPGym's position-only CartPole and Pendulum. `get` builds a
testbed by name and imports only that testbed's module, so that reading one testbed never
pulls in another's dependencies (POPGym's, for the ring).
"""
from __future__ import annotations

import functools

NAMES = ("spring", "ring", "cartpole", "cartpole_reject", "pendulum")
"""The testbeds a run can train on (`TrainConfig.testbed`): the spring; the ring walker; POPGym's
position-only CartPole under each termination rule (`popgym_envs.TERMINATIONS`: `cartpole`
continues past the thresholds, `cartpole_reject` keeps only windows that never terminate); and
POPGym's position-only Pendulum. Every one has its default configuration (protocol §13)."""


@functools.lru_cache(maxsize=None)
def get(name: str):
    """The testbed called `name`, in its default configuration, importing only its own module."""
    if name == "spring":
        from .spring import SpringTestbed
        return SpringTestbed()
    if name == "ring":
        from .ring import RingWalker
        return RingWalker()
    if name in ("cartpole", "cartpole_reject"):
        from .popgym_envs import CartPoleConfig, PositionOnlyCartPole
        return PositionOnlyCartPole(CartPoleConfig(termination="reject" if name.endswith("reject") else "continue"))
    if name == "pendulum":
        from .popgym_envs import PositionOnlyPendulum
        return PositionOnlyPendulum()
    raise ValueError(f"unknown testbed {name!r}; choose one of {', '.join(NAMES)}")
