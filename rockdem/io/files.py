"""Reading input files defensively: regular files only, bounded size, never hanging.

A scene or record path may name anything: a FIFO (``open`` blocks until a writer appears,
for ever), a device (``/dev/zero`` never ends: MemoryError), ``/proc`` files, or a huge file.
:func:`read_input_file` opens without blocking, refuses what is not a regular file and reads at
most a documented number of bytes, so every such input gives one clear error instead.
"""

from __future__ import annotations

import os
import pathlib
import stat

from rockdem.core.errors import SceneError

__all__ = ["MAX_RECORD_BYTES", "MAX_SCENE_BYTES", "read_input_file"]

#: Largest scene file read (bytes). A 10⁵-block scene written out vertex by vertex is ~20 MB.
MAX_SCENE_BYTES = 64 * 2**20
#: Largest acceleration record read (bytes): ~2 million samples.
MAX_RECORD_BYTES = 64 * 2**20

_KINDS = (
    (stat.S_ISDIR, "a folder"),
    (stat.S_ISFIFO, "a FIFO (named pipe)"),
    (stat.S_ISCHR, "a character device"),
    (stat.S_ISBLK, "a block device"),
    (stat.S_ISSOCK, "a socket"),
)


def read_input_file(path, max_bytes: int, what: str, where: str | None = None) -> bytes:
    """Return the bytes of the regular file ``path``, at most ``max_bytes`` of them.

    Parameters
    ----------
    path : str or Path
        The file.
    max_bytes : int
        Largest accepted size.
    what : str
        What the file is, for messages ("scene file", "the acceleration record").
    where : str, optional
        Location for the error (default: the path).

    Raises
    ------
    SceneError
        The file cannot be opened, is not a regular file, or is larger than ``max_bytes``. The
        message never quotes the file's content.
    """
    p = pathlib.Path(path)
    where = where or str(p)
    # O_NONBLOCK: opening a FIFO for reading would otherwise wait for a writer for ever.
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_BINARY", 0)
    try:
        fd = os.open(p, flags)
    except OSError as exc:
        raise SceneError(f"cannot read {what}: {exc.strerror}", where) from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            kind = next((k for test, k in _KINDS if test(st.st_mode)), "not a regular file")
            raise SceneError(f"cannot read {what}: it is {kind}; expected a regular file", where)
        if st.st_size > max_bytes:
            raise SceneError(
                f"cannot read {what}: it has {st.st_size / 2**20:.3g} MiB; expected at most "
                f"{max_bytes / 2**20:.3g} MiB (is this the right file?)",
                where,
            )
        chunks, n = [], 0
        # /proc-like files report size 0 and may produce more: read to the cap, never beyond.
        while n <= max_bytes:
            try:
                block = os.read(fd, min(1 << 20, max_bytes + 1 - n))
            except BlockingIOError:
                block = b""
            except OSError as exc:
                raise SceneError(f"cannot read {what}: {exc.strerror}", where) from None
            if not block:
                break
            chunks.append(block)
            n += len(block)
        if n > max_bytes:
            raise SceneError(
                f"cannot read {what}: it is larger than {max_bytes / 2**20:.3g} MiB (is this "
                "the right file?)",
                where,
            )
        return b"".join(chunks)
    finally:
        os.close(fd)
