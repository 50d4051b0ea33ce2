"""Where numba keeps rockdem's compiled kernels, keyed by a hash of the package's sources.

numba's ``cache=True`` invalidates a cached function only when *its own* file changes; a kernel
that inlines a function from another module (the contact loop inlines every joint law) would
keep stale machine code after that other module changed. Pointing numba at a cache folder
named by a hash of all of rockdem's ``.py`` files makes any source change start from a clean
cache. This must run before any kernel module is imported (``rockdem/__init__.py`` does it
first). A user's ``NUMBA_CACHE_DIR`` is respected as the parent folder.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path


def configure_jit_cache() -> Path:
    """Set numba's cache folder for this rockdem source tree and return it."""
    import numba

    package = Path(__file__).resolve().parent
    digest = hashlib.sha256()
    for path in sorted(package.rglob("*.py")):
        digest.update(str(path.relative_to(package)).encode())
        digest.update(path.read_bytes())
    base = os.environ.get("NUMBA_CACHE_DIR") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.join(Path.home(), ".cache"), "rockdem"
    )
    folder = Path(base) / f"numba-{digest.hexdigest()[:16]}"
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError:
        return Path(numba.config.CACHE_DIR or "")  # unwritable: numba's default behaviour
    numba.config.CACHE_DIR = str(folder)
    prune_jit_caches(folder)
    return folder


#: Cache folders kept besides the current one, and the age (s) below which a folder is never
#: removed (another process may be using it).
KEEP_FOLDERS = 8
MIN_AGE_S = 86400.0


def prune_jit_caches(current: Path, keep: int = KEEP_FOLDERS, min_age_s: float = MIN_AGE_S):
    """Remove old ``numba-<hash>`` folders beside ``current``: every folder but ``current``, the
    ``keep`` most recently modified ones and those modified in the last ``min_age_s`` seconds.
    Each source version leaves one folder (~10 MB); without pruning they accumulate. Errors are
    ignored (a folder in use elsewhere, a read-only cache)."""
    import shutil
    import time

    try:
        others = [p for p in current.parent.glob("numba-*") if p.is_dir() and p != current]
        others.sort(key=lambda p: p.stat().st_mtime, reverse=True)
        now = time.time()
        for p in others[keep:]:
            if now - p.stat().st_mtime > min_age_s:
                shutil.rmtree(p, ignore_errors=True)
    except OSError:
        pass
