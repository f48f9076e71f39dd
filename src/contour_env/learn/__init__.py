"""Learning on top of the classical laws: agent loading and policies (:mod:`.agents`; the safe
agent format :mod:`.safe_agent`; rl-baselines3-zoo run folders :mod:`.zoo`),
SB3 training (:mod:`.training`, built from :mod:`.hyperparams`, :mod:`.algos`, :mod:`.vec`,
:mod:`.validation`, :mod:`.runs` and :mod:`.settings`) and the Optuna tuning of the classical
gains (:mod:`.tuning`)."""
