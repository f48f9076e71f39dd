"""Fixtures more than one test file uses."""

from __future__ import annotations

from pathlib import Path

import pytest


@pytest.fixture
def read_only(tmp_path):
    """A folder nothing can be made in: a ``chmod 555`` one, or, for root (whom modes do not
    stop), ``/sys`` where it is mounted read-only; skipped where neither refuses."""
    d = tmp_path / "ro"
    d.mkdir()
    d.chmod(0o555)
    found = None
    for c in (d, Path("/sys")):
        try:
            (c / ".write-test").write_text("x")
        except OSError:
            found = c
            break
        (c / ".write-test").unlink()
    if found is None:
        d.chmod(0o755)
        pytest.skip("no folder here refuses a write (root, and /sys is writable)")
    yield found
    d.chmod(0o755)
