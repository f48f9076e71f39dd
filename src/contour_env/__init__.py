"""contour-env: a benchmark for learning-augmented contour control of a two-link arm.

Importing the package registers the Gymnasium environment ``ContourTracking-v0``
(:class:`contour_env.envs.env.ContourTrackingEnv`, with the native batched
:class:`contour_env.envs.vector.ContourTrackingVectorEnv` as its ``vector_entry_point``).
"""

import gymnasium as _gym

from contour_env.model.plant import DEFAULT_PARAMS, ArmParams, TwoLinkArm

__all__ = ["ArmParams", "TwoLinkArm", "DEFAULT_PARAMS", "ENV_ID"]
__version__ = "0.1.0"

#: The Gymnasium id of the environment.
ENV_ID = "ContourTracking-v0"

if ENV_ID not in _gym.registry:
    _gym.register(
        id=ENV_ID,
        entry_point="contour_env.envs.env:ContourTrackingEnv",
        vector_entry_point="contour_env.envs.vector:ContourTrackingVectorEnv",
    )
