"""Seeding: one generator per episode and component, so every episode is reproducible alone.

An episode's seed (an int or a :class:`numpy.random.SeedSequence`) is turned into one
``SeedSequence`` per episode, and that into one child per component in the FIXED order of
:data:`COMPONENTS`. Component ``COMPONENTS[i]`` always gets the child with spawn key
``(..., i)``, whatever subset of names is asked for and in whatever order, so

* adding, removing or reordering draws in one component never changes another's stream;
* an episode's streams depend on its own seed only, never on the batch it runs in: a batch of
  episodes gets bit-identical draws to the same episodes run one at a time, provided every
  random draw for an episode comes from that episode's own generators (never one array drawn
  across the batch from a shared generator).

The children are the ones ``SeedSequence.spawn`` would return for a fresh sequence, but they
are built directly from the spawn key, so a ``SeedSequence`` passed in is never mutated and
the same call always gives the same generators.

Names outside :data:`COMPONENTS` are allowed: they get a spawn key derived from a CRC-32 of
the name offset by 2**32, which never collides with the index of a listed component.
"""

from __future__ import annotations

import zlib
from collections.abc import Sequence

import numpy as np

__all__ = [
    "COMPONENTS",
    "episode_seed_sequence",
    "episode_generators",
    "batch_generators",
    "is_seed",
]

#: The random components of an episode, in the fixed order that sets their spawn keys.
#: Append new components at the end: inserting one would change the streams of those after it.
COMPONENTS: tuple[str, ...] = (
    "uncertainty",
    "friction",
    "disturbance",
    "fault",
    "sensor",
    "actuator",
    "initial_state",
    "agent",
)

_EXTRA_OFFSET = 2**32


def _component_key(name: str) -> int:
    if not isinstance(name, str) or not name:
        raise ValueError(f"component name must be a non-empty string, got {name!r}")
    try:
        return COMPONENTS.index(name)
    except ValueError:
        return _EXTRA_OFFSET + zlib.crc32(name.encode("utf-8"))


def is_seed(value: object) -> bool:
    """Whether ``value`` is an episode's seed: an integer >= 0, a numpy integer too, not a bool
    (the one definition the env's, the vector envs' and ``simulate``'s seed checks share)."""
    return (
        isinstance(value, (int, np.integer))
        and not isinstance(value, (bool, np.bool_))
        and value >= 0
    )


def episode_seed_sequence(seed: int | np.random.SeedSequence) -> np.random.SeedSequence:
    """The ``SeedSequence`` of one episode: ``seed`` itself, or ``SeedSequence(seed)``."""
    if isinstance(seed, np.random.SeedSequence):
        return seed
    if isinstance(seed, (bool, np.bool_)) or not isinstance(seed, (int, np.integer)):
        raise ValueError(
            f"seed must be a non-negative int or a numpy SeedSequence, got {seed!r} "
            f"({type(seed).__name__})"
        )
    if seed < 0:
        raise ValueError(f"seed must be a non-negative int, got {seed!r}")
    return np.random.SeedSequence(int(seed))


def episode_generators(
    seed: int | np.random.SeedSequence, names: tuple[str, ...] = COMPONENTS
) -> dict[str, np.random.Generator]:
    """One independent ``Generator`` per named component of the episode seeded by ``seed``.

    The generator of a component depends only on ``seed`` and the component's name (its index
    in :data:`COMPONENTS`), not on which other names are asked for.
    """
    ss = episode_seed_sequence(seed)
    if isinstance(names, str):
        raise ValueError(f"names must be a tuple of component names, got the string {names!r}")
    out: dict[str, np.random.Generator] = {}
    for name in names:
        if name in out:
            raise ValueError(f"names lists component {name!r} twice; expected unique names")
        child = np.random.SeedSequence(
            ss.entropy, spawn_key=(*ss.spawn_key, _component_key(name)), pool_size=ss.pool_size
        )
        out[name] = np.random.Generator(np.random.PCG64(child))
    return out


def batch_generators(
    seeds: Sequence[int | np.random.SeedSequence], names: tuple[str, ...] = COMPONENTS
) -> list[dict[str, np.random.Generator]]:
    """``episode_generators`` for each seed of a batch: element ``i`` serves episode ``i``.

    Pass ``[g[name] for g in batch]`` to a component's ``sample``.
    """
    if isinstance(seeds, (int, np.integer, np.random.SeedSequence)):
        raise ValueError(f"seeds must be a sequence of seeds, got the single seed {seeds!r}")
    return [episode_generators(s, names) for s in seeds]
