"""Experiment `testbeds` (notebook 12_testbeds, ours): the paper's core experiments on a ring walker (exact belief) and POPGym's position-only CartPole and Pendulum.

One folder, the whole experiment: compute.py (runs, data file), plots.py (figures, tables), prose.py (Markdown, captions), claims.py (the audit's rules).
Nothing is imported here: `compute` needs torch, and the plots, prose and claims must not.
"""
