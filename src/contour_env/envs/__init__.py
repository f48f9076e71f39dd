"""Gymnasium front ends over the engines: the env (:mod:`.env`), its native vector env
(:mod:`.vector`), the SB3 VecEnv (:mod:`.sb3`) and the renderer (:mod:`.render`)."""
