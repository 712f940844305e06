"""What a training run may be: its model kinds, training targets and anti-collapse regularisers.

The vocabulary of `train.TrainConfig`, on the ground floor so that the command line can offer it
(`python -m uwm train --help`, `check-data`, `audit`) without importing torch. `uwm.train`
re-exports these names and refuses any other value.
"""

MODELS = ("uwm", "lstm", "gru", "ortho", "mlp", "supervised")
"""UWM-JEPA, the four vector JEPAs, and the supervised control"""
TARGETS = ("teacher", "counterfactual", "passive", "label")
"""teacher-forced, counterfactual (simulated under other actions), action-free, and the
supervised control's label"""
REGULARISERS = ("none", "contrastive", "ema_only", "ema_vicreg", "ema_barlow", "ema_logdet")
"""the anti-collapse protocols of the sweep (Table S1)"""
