"""Testbeds: partially observed environments that the paper's protocol can run on (issue #25).

`base` says what a testbed provides (the `Testbed` protocol, the `Episodes` it samples, the
fixed tokenisation rule and the leakage diagnostic); `spring` wraps the package's own simulator
(`uwm.env`, unchanged); `ring` is a hidden Markov chain whose belief is exact (the forward
algorithm); `popgym_envs` wraps POPGym's position-only CartPole and Pendulum. This file imports
nothing, so that reading one testbed never pulls in another's dependencies.
"""
