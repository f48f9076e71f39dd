"""Learning on top of the classical laws: agent loading and policies (:mod:`.agents`),
SB3 training (:mod:`.training`) and the Optuna tuning of the classical gains (:mod:`.tuning`)."""
