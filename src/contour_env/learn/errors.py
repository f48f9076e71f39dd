"""The error of a bad argument to the training command (shared by the ``learn`` modules)."""

from __future__ import annotations

__all__ = ["UsageError"]


class UsageError(Exception):
    """A bad argument: ``main`` prints its message as one line and exits with status 2."""
