"""Atomic file output: a file is either the complete new version or the untouched old one.

Every rockdem output goes through this module. The data are written to a temporary file in the
*same* folder as the target (so that the final :func:`os.replace` is a rename within one file
system, which POSIX and Windows both perform atomically), flushed and fsynced, and only then
renamed over the target. A crash, a full disk or an exception in the middle of writing therefore
never leaves a truncated ``history.csv`` or frame behind; at worst a ``.<name>.<random>.tmp``
leftover, which the next run in that folder removes (:mod:`rockdem.io.outdir`).
"""

from __future__ import annotations

import contextlib
import os
import pathlib
import tempfile
from collections.abc import Iterator
from typing import IO, Any

import numpy as np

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


def prepare_output_dir(
    out: str | os.PathLike, keep: bool = False, overwrite: bool = False
) -> pathlib.Path:
    """Create an output folder and clear the outputs of a previous rockdem run from it.

    A thin wrapper of :class:`rockdem.io.outdir.OutputFolder` (which the runner uses, with the
    folder locked for the whole run): only the files the folder's manifest lists are removed,
    never a file rockdem did not write; a folder with files but no manifest is refused unless
    ``overwrite``. Then ``out/frames`` is created.

    Parameters
    ----------
    out : str or os.PathLike
        Output folder; created with its parents if missing.
    keep : bool, default False
        If True (to continue a run from a checkpoint), remove only the leftover temporaries of
        interrupted writes; keep every output.
    overwrite : bool, default False
        Accept a folder rockdem did not write, replacing only files with rockdem's output names.

    Returns
    -------
    pathlib.Path
        The output folder `out`.

    Raises
    ------
    OutputError
        If `out` is not a folder, cannot be created or written, is in use by another run, or
        holds files rockdem did not write (without ``overwrite``).
    """
    from rockdem.io.outdir import OutputFolder

    with OutputFolder.acquire(out) as folder:
        return folder.prepare(resume=keep, overwrite=overwrite)
