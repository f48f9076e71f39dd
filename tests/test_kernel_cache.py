"""numba's cache of the compiled engine follows every source file its kernels depend on.

numba checks only the stamp of the file that defines a kernel; ``engine.notice.refresh_cache``
drops a module's cache when a file its kernels call changes (issue noticed in session 6: an
edit of fastmath.py or lissajous.py left the lane kernel's cache, and its old code, in place).
"""

from __future__ import annotations

import types
from pathlib import Path

from contour_env.engine.notice import KERNEL_FILES, engine_sources, refresh_cache, sources_digest


def _namespace(tmp_path: Path, module: str = "pkg.mod"):
    """A module namespace with one caching 'dispatcher' whose cache folder is tmp_path/cache."""
    cache = tmp_path / "cache"
    cache.mkdir(exist_ok=True)
    kernel = types.SimpleNamespace(
        _cache=types.SimpleNamespace(cache_path=str(cache)),
        py_func=types.SimpleNamespace(__module__=module),
    )
    return {"__name__": module, "kernel": kernel, "other": 1}, cache


def _entries(cache: Path) -> list[str]:
    for name in ("mod.k-1.py311.nbi", "mod.k-1.py311.1.nbc", "other.k-3.py311.nbi"):
        (cache / name).write_text("cached")
    return sorted(p.name for p in cache.iterdir() if not p.name.endswith(".sources"))


def test_a_changed_dependency_drops_the_modules_cache_and_only_its(tmp_path):
    ns, cache = _namespace(tmp_path)
    dep, own = tmp_path / "dep.py", tmp_path / "mod.py"
    dep.write_text("x = 1\n")
    own.write_text("y = 2\n")
    _entries(cache)
    assert refresh_cache(ns, [dep, own])  # no stamp yet: what made the cache is unknown
    assert sorted(p.name for p in cache.iterdir()) == ["mod.sources", "other.k-3.py311.nbi"]
    assert (cache / "mod.sources").read_text().strip() == sources_digest([dep, own])

    _entries(cache)
    assert not refresh_cache(ns, [dep, own])  # unchanged sources: the cache stays
    assert len(list(cache.glob("mod.*.nb?"))) == 2

    dep.write_text("x = 3\n")  # the dependency changes, the module's own file does not
    assert refresh_cache(ns, [dep, own])
    assert not list(cache.glob("mod.*.nb?")) and (cache / "other.k-3.py311.nbi").exists()
    assert not refresh_cache(ns, [dep, own])


def test_only_the_content_counts_not_the_file_time(tmp_path):
    ns, cache = _namespace(tmp_path)
    src = tmp_path / "mod.py"
    src.write_text("y = 2\n")
    refresh_cache(ns, [src])
    _entries(cache)
    src.write_text("y = 2\n")  # rewritten, same bytes (a checkout, a reinstall)
    assert not refresh_cache(ns, [src])
    assert len(list(cache.glob("mod.*.nb?"))) == 2


def test_a_module_without_caching_kernels_is_left_alone(tmp_path):
    ns, cache = _namespace(tmp_path)
    ns["kernel"].py_func.__module__ = "elsewhere"  # imported from another module
    src = tmp_path / "mod.py"
    src.write_text("")
    assert not refresh_cache(ns, [src])
    assert not (cache / "mod.sources").exists()


def test_every_caching_engine_module_stamps_its_dependencies():
    """The real modules: each one's stamp is the digest of its file and those it calls."""
    import contour_env.engine.kernel
    import contour_env.envs.fast_step as fs

    for name in KERNEL_FILES:
        mod = __import__(f"contour_env.engine.{name[:-3]}", fromlist=["_"])
        ns = vars(mod)
        kernel = next(v for v in ns.values() if getattr(v, "_cache", None) is not None
                      and getattr(v.py_func, "__module__", "") == mod.__name__)  # fmt: skip
        stamp = Path(kernel._cache.cache_path) / f"{name[:-3]}.sources"
        assert stamp.read_text().strip() == sources_digest(engine_sources(name)), name
    assert engine_sources("lanes.py")[-1].name == "lanes.py"
    assert [p.name for p in engine_sources("kernel.py")] == list(KERNEL_FILES)
    import contour_env.envs.mix_step as ms

    for mod, kernel in ((fs, fs._post_step), (ms, ms._mix_run)):
        stamp = Path(kernel._cache.cache_path) / f"{mod.__name__.rsplit('.', 1)[-1]}.sources"
        assert stamp.read_text().strip() == sources_digest(mod.CACHE_SOURCES)
    assert contour_env.engine.kernel is not None


#: Imports of the env's caching modules that no compiled function reads (Python-side only).
_PYTHON_ONLY = {("fast_step", "contour_env.model.contours")}


def test_the_env_kernels_stamps_cover_every_module_they_import_from():
    """numba compiles a module-level constant into the kernel that reads it, and its cache
    follows only the kernel's own file: an edit of ``envs/config.py``'s ``OBS_SCALES`` or
    ``REWARD_SCALES`` left ``_post_step`` on the old values. Every contour_env module the
    env's caching modules import from is in their ``CACHE_SOURCES`` (or listed above as
    Python-side only)."""
    import ast
    import importlib

    for short in ("fast_step", "mix_step"):
        mod = importlib.import_module(f"contour_env.envs.{short}")
        sources = {Path(f).resolve() for f in mod.CACHE_SOURCES}
        assert Path(mod.__file__).resolve() in sources
        tree = ast.parse(Path(mod.__file__).read_text())
        for node in tree.body:
            if not (
                isinstance(node, ast.ImportFrom) and (node.module or "").startswith("contour_env")
            ):
                continue
            if node.module == "contour_env.engine.notice" or (short, node.module) in _PYTHON_ONLY:
                continue
            dep = Path(importlib.import_module(node.module).__file__).resolve()
            assert dep in sources, f"{short} imports {node.module}, missing from CACHE_SOURCES"
