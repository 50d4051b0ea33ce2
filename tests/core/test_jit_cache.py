"""Pruning of old compiled-kernel cache folders (rockdem/_jit_cache.py)."""

from __future__ import annotations

import os
import time

from rockdem._jit_cache import prune_jit_caches


def test_prune_keeps_current_recent_and_newest_folders(tmp_path):
    now = time.time()
    current = tmp_path / "numba-current"
    current.mkdir()
    ages = {"new0": 10.0, "new1": 20.0, "old0": 3 * 86400.0, "old1": 4 * 86400.0}
    for name, age in ages.items():
        p = tmp_path / f"numba-{name}"
        p.mkdir()
        (p / "x.nbi").write_text("x")
        os.utime(p, (now - age, now - age))
    (tmp_path / "other").mkdir()  # not a cache folder: never touched
    os.utime(current, (now - 10 * 86400.0, now - 10 * 86400.0))  # current: kept whatever age
    prune_jit_caches(current, keep=1, min_age_s=86400.0)
    left = sorted(p.name for p in tmp_path.iterdir())
    # new0 is the newest kept; new1 is younger than a day; old0/old1 are beyond keep and old.
    assert left == ["numba-current", "numba-new0", "numba-new1", "other"]


def test_kernel_sources_cover_every_compiled_module_and_what_it_imports():
    """The cache hash covers every module importing numba and the rockdem modules those import
    at module level (the contact loop inlines the laws, so the laws must be in it), and leaves
    out pure-Python layers whose edits cannot reach machine code."""
    import re
    from pathlib import Path

    import rockdem
    from rockdem._jit_cache import kernel_sources

    package = Path(rockdem.__file__).resolve().parent
    hashed = {p.relative_to(package).as_posix() for p in kernel_sources(package)}
    for path in package.rglob("*.py"):
        if re.search(r"^(from numba|import numba)", path.read_text("utf-8"), re.M):
            assert path.relative_to(package).as_posix() in hashed
    assert "laws/coulomb.py" in hashed and "core/layout.py" in hashed
    assert "scene/scene.py" not in hashed and "runner/runner.py" not in hashed


def test_kernel_sources_follow_module_level_imports_only(tmp_path):
    from rockdem._jit_cache import kernel_sources

    pkg = tmp_path / "rockdem"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "sub" / "__init__.py").write_text("")
    (pkg / "sub" / "kern.py").write_text(
        "from numba import njit\nfrom rockdem.sub import consts\n"
        "def f():\n    from rockdem.sub import lazy\n"
    )
    (pkg / "sub" / "consts.py").write_text("A = 1\n")
    (pkg / "sub" / "lazy.py").write_text("B = 2\n")
    (pkg / "other.py").write_text("C = 3\n")
    names = {p.relative_to(pkg).as_posix() for p in kernel_sources(pkg)}
    assert names == {"sub/__init__.py", "sub/kern.py", "sub/consts.py"}
