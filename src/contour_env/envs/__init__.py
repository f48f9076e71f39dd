"""Gymnasium front ends over the engines: the env (:mod:`.env`), its settings (:mod:`.config`),
the batched core they all step (:mod:`.core`), the native vector env (:mod:`.vector`), the SB3
VecEnv (:mod:`.sb3`) and the renderer (:mod:`.render`)."""
