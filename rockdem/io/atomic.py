"""Atomic file output: a file is either the complete new version or the untouched old one.

Every rockdem output goes through this module. The data are written to a temporary file in the
*same* folder as the target (so that the final :func:`os.replace` is a rename within one file
system, which POSIX and Windows both perform atomically), flushed and fsynced, and only then
renamed over the target. A crash, a full disk or an exception in the middle of writing therefore
never leaves a truncated ``history.csv`` or frame behind; at worst a ``*.tmp`` leftover, which
:func:`prepare_output_dir` removes on the next run.
"""

from __future__ import annotations

import contextlib
import os
import pathlib
import shutil
import tempfile
from collections.abc import Iterator
from typing import IO, Any

import numpy as np

from rockdem.errors import RockdemError

__all__ = [
    "TMP_SUFFIX",
    "atomic_open",
    "atomic_savez",
    "atomic_write_bytes",
    "atomic_write_text",
    "prepare_output_dir",
    "temporary_path",
    "commit_temporary",
]

#: Suffix of every temporary file; :func:`prepare_output_dir` removes leftovers with it.
TMP_SUFFIX = ".tmp"

# Files and folders a previous run may have left in an output folder. Only these are removed
# by prepare_output_dir, so a user's notes or scripts next to the results survive.
_OUTPUT_FILES = ("history.csv", "summary.json", "figure.png", "bonds.csv")
_OUTPUT_DIRS = ("frames",)
_OUTPUT_GLOBS = ("checkpoint*.npz", "*" + TMP_SUFFIX)

_umask_cache: int | None = None


def _umask() -> int:
    """Return the process umask (read once; the value is only needed for file permissions)."""
    global _umask_cache
    if _umask_cache is None:
        # There is no way to read the umask without setting it; do it once, not per file,
        # to keep the window in which another thread could create a file with umask 0 tiny.
        mask = os.umask(0o022)
        os.umask(mask)
        _umask_cache = mask
    return _umask_cache


def _fsync_dir(folder: pathlib.Path) -> None:
    """Fsync a folder so that a rename in it survives a power loss (best effort).

    Opening a directory is not possible on Windows, and some file systems refuse to fsync one;
    the rename itself is already atomic, only its durability is at stake, so errors are ignored.
    """
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def temporary_path(path: str | os.PathLike) -> tuple[pathlib.Path, pathlib.Path]:
    """Create an empty temporary file next to `path` for a writer that needs a file name.

    Some writers (meshio) only accept a file name, not a file object. They write to the
    returned temporary name, and :func:`commit_temporary` then moves it into place.

    Parameters
    ----------
    path : str or os.PathLike
        Final file name. Its folder must exist.

    Returns
    -------
    target : pathlib.Path
        `path` as an absolute path.
    tmp : pathlib.Path
        Temporary file in the same folder, named ``.<name>.<random>.tmp`` (hidden, and removed
        by :func:`prepare_output_dir` if a crash leaves it behind).
    """
    target = pathlib.Path(path).absolute()
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=TMP_SUFFIX, dir=target.parent)
    os.close(fd)
    return target, pathlib.Path(tmp)


def commit_temporary(
    tmp: str | os.PathLike, target: str | os.PathLike, *, fsync: bool = True
) -> None:
    """Fsync the finished temporary file `tmp` and atomically rename it to `target`.

    On failure the temporary file is removed and `target` is left as it was.

    Parameters
    ----------
    tmp : str or os.PathLike
        Completely written and closed temporary file (from :func:`temporary_path`).
    target : str or os.PathLike
        Final file name, in the same folder as `tmp`.
    fsync : bool, default True
        Fsync `tmp` before the rename; False only if the caller has already done so.
    """
    tmp = pathlib.Path(tmp)
    target = pathlib.Path(target)
    try:
        # mkstemp creates files with mode 0600; give the result the permissions an ordinary
        # open() would have, so that results stay readable by colleagues and web servers.
        os.chmod(tmp, 0o666 & ~_umask())
        if fsync:
            # Reopen only to fsync: writers like meshio close their file themselves, and a
            # rename before the data reach the disk could leave an empty file after a crash.
            with open(tmp, "rb+") as f:
                os.fsync(f.fileno())
        os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    _fsync_dir(target.parent)


@contextlib.contextmanager
def atomic_open(path: str | os.PathLike, mode: str = "w", **kw: Any) -> Iterator[IO[Any]]:
    """Open a file for writing so that it appears complete or not at all.

    Yields a file object on a temporary file in the same folder as `path`. When the ``with``
    body finishes normally the file is flushed, fsynced and renamed over `path`
    (:func:`os.replace`). When the body raises, the temporary file is deleted and any existing
    `path` is left untouched; the exception propagates.

    Parameters
    ----------
    path : str or os.PathLike
        Final file name. Its folder must exist.
    mode : {"w", "wt", "wb"}
        Write mode; text mode unless ``"b"`` is given. Reading, appending and ``"+"`` modes are
        refused because the temporary file starts empty.
    **kw
        Passed to :func:`open` (e.g. ``newline=""``). Text mode defaults to
        ``encoding="utf-8"`` so that outputs do not depend on the locale.

    Yields
    ------
    file object
        Writable file object on the temporary file.

    Raises
    ------
    ValueError
        If `mode` is not a plain write mode.
    """
    if mode not in ("w", "wt", "wb"):
        raise ValueError(f"atomic_open: mode must be 'w', 'wt' or 'wb', got {mode!r}")
    if "b" not in mode:
        kw.setdefault("encoding", "utf-8")
    target, tmp = temporary_path(path)
    try:
        with open(tmp, mode, **kw) as f:
            yield f
            f.flush()
            os.fsync(f.fileno())
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    commit_temporary(tmp, target, fsync=False)


def atomic_write_text(path: str | os.PathLike, text: str) -> None:
    """Write `text` to `path` atomically, UTF-8 encoded, without newline translation.

    Parameters
    ----------
    path : str or os.PathLike
        Final file name. Its folder must exist.
    text : str
        Complete file content.
    """
    # newline="" keeps "\n" as written on every platform, so outputs are byte-identical.
    with atomic_open(path, "w", newline="") as f:
        f.write(text)


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> None:
    """Write `data` to `path` atomically.

    Parameters
    ----------
    path : str or os.PathLike
        Final file name. Its folder must exist.
    data : bytes
        Complete file content.
    """
    with atomic_open(path, "wb") as f:
        f.write(data)


def atomic_savez(path: str | os.PathLike, **arrays: Any) -> None:
    """Save arrays to an uncompressed NumPy ``.npz`` archive atomically.

    Unlike :func:`numpy.savez` given a file name, no ``.npz`` suffix is appended: the archive
    is written exactly to `path`.

    Parameters
    ----------
    path : str or os.PathLike
        Final file name, conventionally ending in ``.npz``. Its folder must exist.
    **arrays : array_like
        Arrays stored under their keyword names; read back with ``numpy.load(path)``.
    """
    # Uncompressed: checkpoints are written often and read rarely, and float state barely
    # compresses anyway.
    with atomic_open(path, "wb") as f:
        np.savez(f, **arrays)


def prepare_output_dir(out: str | os.PathLike, keep: bool = False) -> pathlib.Path:
    """Create an output folder and clear the outputs of a previous run from it.

    Removes only what rockdem writes: ``history.csv``, ``summary.json``, ``figure.png``,
    ``bonds.csv``, ``checkpoint*.npz``, the whole ``frames/`` folder and ``*.tmp`` leftovers of
    interrupted writes. Any other file in `out` is kept. Then ``out/frames`` is created.

    Parameters
    ----------
    out : str or os.PathLike
        Output folder; created with its parents if missing.
    keep : bool, default False
        If True (to continue a run from a checkpoint), remove only the ``*.tmp`` leftovers of
        interrupted writes in `out` and ``out/frames``; keep every output.

    Returns
    -------
    pathlib.Path
        The output folder `out`.

    Raises
    ------
    RockdemError
        If `out` (or ``out/frames``) exists but is not a folder, or cannot be created.
    """
    out = pathlib.Path(out)
    if out.exists() and not out.is_dir():
        raise RockdemError(f"output folder {str(out)!r} exists and is not a folder")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise RockdemError(f"cannot create output folder {str(out)!r}: {exc}") from exc

    if not keep:
        stale: list[pathlib.Path] = [out / name for name in _OUTPUT_FILES]
        for pattern in _OUTPUT_GLOBS:
            stale.extend(out.glob(pattern))
        for p in stale:
            # Only regular files (or symlinks, which are unlinked, never followed): a folder
            # that happens to be called "history.csv" is the user's, not ours.
            if p.is_symlink() or p.is_file():
                p.unlink(missing_ok=True)
        for name in _OUTPUT_DIRS:
            d = out / name
            if d.is_symlink():
                # Never rmtree through a link: it would delete the user's data elsewhere.
                d.unlink()
            elif d.is_dir():
                shutil.rmtree(d)

    else:
        # A run killed while writing leaves its temporary files behind (a SIGKILL gives the
        # writer no chance to remove them); they are never outputs, so a resumed run drops them.
        for folder in (out, out / "frames"):
            for p in folder.glob("*" + TMP_SUFFIX) if folder.is_dir() else ():
                if p.is_symlink() or p.is_file():
                    p.unlink(missing_ok=True)

    frames = out / "frames"
    if frames.exists() and not frames.is_dir():
        raise RockdemError(f"{str(frames)!r} exists and is not a folder")
    frames.mkdir(exist_ok=True)
    return out
