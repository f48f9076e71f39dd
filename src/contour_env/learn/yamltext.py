"""The loader for YAML that people write by hand, kept here under its old name: it lives in
:mod:`contour_env.model.yamltext` (one loader for scenario files and for ``--env-kwargs``,
``--hyperparams``, hyperparameter and sweep files: ``1e-3`` is a float, as in YAML 1.2, and a
key given twice is refused)."""

from __future__ import annotations

from contour_env.model.yamltext import DuplicateKeyError, load

__all__ = ["DuplicateKeyError", "load"]
