"""contour-env: a benchmark for learning-augmented contour control of a two-link arm."""

from contour_env.plant import DEFAULT_PARAMS, ArmParams, TwoLinkArm

__all__ = ["ArmParams", "TwoLinkArm", "DEFAULT_PARAMS"]
__version__ = "0.1.0"
