"""Where numba keeps rockdem's compiled kernels, keyed by a hash of the package's sources.

numba's ``cache=True`` invalidates a cached function only when *its own* file changes; a kernel
that inlines a function from another module (the contact loop inlines every joint law) would
keep stale machine code after that other module changed. Pointing numba at a cache folder
named by a hash of all of rockdem's ``.py`` files makes any source change start from a clean
cache. This must run before any kernel module is imported (``rockdem/__init__.py`` does it
first). A user's ``NUMBA_CACHE_DIR`` is respected as the parent folder.

Only the sources compiled code can depend on enter the hash (:func:`kernel_sources`): every
module that imports numba, and every rockdem module those import at module level, transitively
(a compiled function sees other modules' functions and constants only through module-level
imports; an import inside a Python function cannot reach machine code). Editing a pure-Python
layer (scene, runner, io, a solver's Python driver) therefore keeps the compiled kernels.
"""

from __future__ import annotations

import hashlib
import os
import re
from pathlib import Path

#: Module-level rockdem imports (``from rockdem.x import a, b`` / ``import rockdem.x``), at the
#: start of a line: imports indented inside functions are deliberately not followed.
_TOP_IMPORT = re.compile(
    r"^(?:from\s+(rockdem[\w.]*)\s+import\s+(\([^)]*\)|[^\n]+)|import\s+(rockdem[\w.]*))", re.M
)
_NUMBA_IMPORT = re.compile(r"^(?:from numba|import numba)", re.M)


def _module_name(package: Path, path: Path) -> str:
    parts = list(path.relative_to(package.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def kernel_sources(package: Path) -> list[Path]:
    """The package's ``.py`` files compiled code can depend on, sorted: the modules importing
    numba and the closure of their module-level rockdem imports (with the packages that hold
    them; the top-level ``rockdem/__init__.py`` is not followed, it only configures)."""
    texts = {_module_name(package, p): (p, p.read_text("utf-8")) for p in package.rglob("*.py")}

    def imported(text: str) -> set[str]:
        names = set()
        for m in _TOP_IMPORT.finditer(text):
            if m.group(3):
                names.add(m.group(3))
                continue
            names.add(m.group(1))
            names.update(f"{m.group(1)}.{n}" for n in re.findall(r"\w+", m.group(2)))
        found = set()
        for name in names:
            parts = name.split(".")
            found.update(".".join(parts[:i]) for i in range(2, len(parts) + 1))
        return {n for n in found if n in texts}

    todo = [name for name, (_, text) in texts.items() if _NUMBA_IMPORT.search(text)]
    closure = set(todo)
    while todo:
        for dep in imported(texts[todo.pop()][1]) - closure:
            closure.add(dep)
            todo.append(dep)
    return sorted(texts[name][0] for name in closure)


def configure_jit_cache() -> Path:
    """Set numba's cache folder for this rockdem source tree and return it."""
    import numba

    package = Path(__file__).resolve().parent
    digest = hashlib.sha256()
    for path in kernel_sources(package):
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
