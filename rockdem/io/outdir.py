"""Output folders: who owns which file, one run at a time, and checks before a run starts.

An output folder holds two small files of rockdem's own besides the results:

``.rockdem-manifest``
    The files rockdem wrote into the folder, one JSON object per line (append-only, so
    recording a file costs O(1) however many frames the run writes). A file is *claimed*
    (``{"path": "frames/blocks_0003.vtu"}``) before it is written and *recorded* with its size
    and SHA-256 after (``{"path": ..., "size": ..., "sha256": ...}``); the last line of a path
    wins. A file is rockdem's only if the manifest names it: a new run removes exactly the
    files of the manifest and never anything else, and a folder that holds files but no
    manifest (the user's folder, or one written by an older rockdem) is refused unless the
    caller passes ``overwrite`` (``rockdem run --overwrite``), which lets rockdem replace the
    files that carry its own output names (``history.csv``, ``frames/blocks_0000.vtu``, ...)
    while still keeping every other file. ``--resume`` checks the frames a checkpoint lists
    against their recorded sizes and hashes (:meth:`OutputFolder.check_recorded`).
``.rockdem-lock``
    Held (``flock``) by the run writing into the folder, with its pid, host and start time in
    it; a second run into the same folder gets one error naming that run. The kernel drops the
    lock when its process dies, even by SIGKILL, so a lock file left behind by a killed run is
    stale by construction and simply taken over.

:func:`estimate_output_bytes` predicts the size of a run's outputs from its record and frame
counts, so that a run that would fill a disk is refused before it starts (``[output]
max_output_gb``, :data:`DEFAULT_MAX_OUTPUT_GB`).
"""

from __future__ import annotations

import contextlib
import datetime
import errno
import hashlib
import json
import os
import pathlib
import re
import shutil
import socket
from collections.abc import Iterable, Iterator

from rockdem.core.errors import OutputError, OutputWarning

__all__ = [
    "DEFAULT_MAX_OUTPUT_GB",
    "LOCK_FILE",
    "MANIFEST_FILE",
    "WARN_OUTPUT_BYTES",
    "OutputFolder",
    "estimate_output_bytes",
    "is_output_name",
    "os_error_text",
]

MANIFEST_FILE = ".rockdem-manifest"
LOCK_FILE = ".rockdem-lock"
_MANIFEST_HEADER = {"manifest": "rockdem-outputs", "version": 1}

#: A predicted output above this size (bytes) is run with a warning.
WARN_OUTPUT_BYTES = 1e9

# Names rockdem gives its outputs: in the folder, and in frames/. ``--overwrite`` may replace
# files with these names (and only these) in a folder rockdem did not write.
_TOP_NAMES = frozenset(
    {
        "history.csv",
        "history.partial.csv",
        "summary.json",
        "figure.png",
        "bonds.csv",
        "checkpoint.npz",
        "fos.json",
        "fos.png",
    }
)
_FRAME_NAME = re.compile(
    r"(?:(?:blocks|contacts|bonds)_\d{4,}\.vtu|(?:series|contacts|bonds)\.pvd)"
)
# A temporary file of rockdem.io.atomic.temporary_path: ".<target name>.<8 random chars>.tmp"
# (tempfile.mkstemp's alphabet). Only these are removed as leftovers, never "notes.tmp".
_TMP_NAME = re.compile(r"\.(?P<target>.+)\.[a-z0-9_]{8}\.tmp")

#: Largest predicted output of one run (GB = 1e9 bytes) unless ``[output] max_output_gb``.
DEFAULT_MAX_OUTPUT_GB = 20.0


def is_output_name(rel: str) -> bool:
    """True if ``rel`` (a folder-relative POSIX path) is a name rockdem gives an output."""
    head, _, tail = rel.rpartition("/")
    if head == "":
        return tail in _TOP_NAMES or tail == "frames"
    return head == "frames" and _FRAME_NAME.fullmatch(tail) is not None


def _tmp_target(rel: str) -> str | None:
    """The output a temporary file of ours was going to become, or None."""
    head, _, tail = rel.rpartition("/")
    m = _TMP_NAME.fullmatch(tail)
    if m is None:
        return None
    return f"{head}/{m['target']}" if head else m["target"]


def os_error_text(exc: OSError) -> str:
    """``strerror`` of an OSError with the file it concerns, e.g. "No space left on device"."""
    text = exc.strerror or str(exc)
    if exc.errno == errno.ENOSPC:
        text = "No space left on device (disk full)"
    name = exc.filename
    return f"{text} ({pathlib.Path(name).name})" if name else text


def _sha256_file(path: pathlib.Path) -> tuple[int, str]:
    h = hashlib.sha256()
    n = 0
    with open(path, "rb") as f:
        while block := f.read(1 << 20):
            h.update(block)
            n += len(block)
    return n, h.hexdigest()


def _try_lock(fd: int) -> bool:
    """Take an exclusive lock on ``fd`` without waiting; False if another process holds it.

    Raises OSError (e.g. ENOLCK, ENOTSUP) if the file system cannot lock at all."""
    try:
        import fcntl
    except ImportError:  # Windows: a byte-range lock, also released when the process dies
        import msvcrt

        try:
            msvcrt.locking(fd, msvcrt.LK_NBLCK, 1)
        except OSError:
            return False
        return True
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        return False
    except OSError as exc:
        if exc.errno in (errno.EAGAIN, errno.EACCES):
            return False
        raise
    return True


def _listing(folder: pathlib.Path) -> list[str]:
    """Folder-relative names of the entries in ``folder`` and in ``folder/frames``."""
    names = sorted(os.listdir(folder))
    frames = folder / "frames"
    if "frames" in names and frames.is_dir() and not frames.is_symlink():
        names += [f"frames/{n}" for n in sorted(os.listdir(frames))]
    return names


class OutputFolder:
    """An output folder locked for one run, with its manifest (see the module docs).

    Use :meth:`acquire` to create/lock it, then :meth:`prepare` before writing, record each
    written file with :meth:`writing` (or :meth:`claim` / :meth:`record`), and :meth:`release`
    at the end (also on errors).

    Parameters
    ----------
    path : path
        The folder.
    where : str, optional
        The scene file, prefixed to every error message.
    """

    def __init__(self, path, where: str | None = None):
        self.path = pathlib.Path(path)
        self.where = where
        self.owned: dict[str, dict] | None = None
        self.created = False
        self._lock_fd: int | None = None
        self._manifest = None

    # ------------------------------------------------------------------ errors
    def error(self, message: str) -> OutputError:
        """An :class:`~rockdem.core.errors.OutputError` located at this folder."""
        loc = f"output folder {str(self.path)!r}"
        return OutputError(message, f"{self.where}: {loc}" if self.where else loc)

    def os_error(self, exc: OSError, doing: str) -> OutputError:
        return self.error(f"cannot {doing}: {os_error_text(exc)}")

    # ------------------------------------------------------------------ lock
    @classmethod
    def acquire(cls, path, where: str | None = None, create: bool = True) -> OutputFolder:
        """Create the folder (with its parents) if ``create`` and lock it for this process.

        Raises
        ------
        OutputError
            The path is not a folder, cannot be created or written (read-only, no permission,
            disk full), or another run holds the lock.
        """
        self = cls(path, where)
        p = self.path
        if p.exists() and not p.is_dir():
            raise self.error("exists and is not a folder")
        if not p.exists():
            if not create:
                raise self.error("does not exist")
            try:
                p.mkdir(parents=True, exist_ok=True)
            except OSError as exc:
                raise self.os_error(exc, "create it") from None
            self.created = True
        self._lock()
        try:
            self.owned = self._read_manifest()
        except BaseException:
            self.release()
            raise
        return self

    def _lock(self) -> None:
        lock = self.path / LOCK_FILE
        for _ in range(20):
            try:
                fd = os.open(lock, os.O_RDWR | os.O_CREAT, 0o644)
            except OSError as exc:
                raise self.os_error(exc, "write in it") from None
            try:
                locked = _try_lock(fd)
            except OSError as exc:
                # Some network file systems cannot lock at all: run unlocked, but say so.
                import warnings

                warnings.warn(
                    f"output folder {str(self.path)!r}: the file system cannot lock files "
                    f"({os_error_text(exc)}); nothing stops a second run into this folder",
                    OutputWarning,
                    stacklevel=2,
                )
                locked = True
            if not locked:
                try:
                    info = json.loads(os.read(fd, 4096) or b"{}")
                except ValueError:
                    info = {}
                os.close(fd)
                who = ", ".join(
                    f"{k} {info[k]}" for k in ("pid", "host", "started") if info.get(k) is not None
                )
                raise self.error(
                    f"is in use by another rockdem run ({who or 'unknown process'}); wait for it "
                    "to finish or choose another output folder"
                )
            # The holder may have removed the file between our open and our lock: then we hold
            # a lock on a deleted file and must try again on the current one.
            try:
                same = os.stat(lock).st_ino == os.fstat(fd).st_ino
            except FileNotFoundError:
                same = False
            if not same:
                os.close(fd)
                continue
            info = {
                "pid": os.getpid(),
                "host": socket.gethostname(),
                "started": datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M:%S UTC"),
            }
            try:
                os.ftruncate(fd, 0)
                os.write(fd, (json.dumps(info) + "\n").encode())
            except OSError as exc:
                os.close(fd)
                raise self.os_error(exc, "write in it") from None
            self._lock_fd = fd
            return
        raise self.error("cannot take its lock file (it keeps being replaced)")

    def release(self) -> None:
        """Close the manifest and drop the lock (idempotent; never raises for I/O). A folder
        this object created and nothing was written into (a run refused before it started)
        is removed again."""
        if self._manifest is not None:
            with contextlib.suppress(OSError):
                self._manifest.close()
            self._manifest = None
        if self._lock_fd is not None:
            with contextlib.suppress(OSError):
                os.unlink(self.path / LOCK_FILE)
            with contextlib.suppress(OSError):
                os.close(self._lock_fd)
            self._lock_fd = None
        if self.created:
            with contextlib.suppress(OSError):
                self.path.rmdir()  # only succeeds if empty
            self.created = self.path.exists()

    def __enter__(self) -> OutputFolder:
        return self

    def __exit__(self, *exc) -> None:
        self.release()

    # ------------------------------------------------------------------ manifest
    def _read_manifest(self) -> dict[str, dict] | None:
        """path -> last manifest entry, or None when the folder has no manifest."""
        p = self.path / MANIFEST_FILE
        if not p.is_file() or p.is_symlink():
            return None
        owned: dict[str, dict] = {}
        try:
            text = p.read_bytes().decode("utf-8", errors="replace")
        except OSError as exc:
            raise self.os_error(exc, "read its manifest") from None
        lines = text.split("\n")
        try:
            header = json.loads(lines[0])
        except ValueError:
            header = None
        if header != _MANIFEST_HEADER:
            return None
        for line in lines[1:]:
            # A run killed while appending leaves a cut last line: skipped.
            try:
                e = json.loads(line)
            except ValueError:
                continue
            if isinstance(e, dict) and isinstance(e.get("path"), str):
                owned[e["path"]] = e
        return owned

    def _open_manifest(self, fresh: bool) -> None:
        p = self.path / MANIFEST_FILE
        if fresh:
            from rockdem.io.atomic import atomic_write_text

            atomic_write_text(p, json.dumps(_MANIFEST_HEADER) + "\n")
            self.owned = {}
        self._manifest = open(p, "ab")  # noqa: SIM115 - kept open for the run
        if not fresh and self._manifest.tell() > 0:
            with open(p, "rb") as f:
                f.seek(-1, os.SEEK_END)
                if f.read(1) != b"\n":  # a cut last line: start the next entry on its own line
                    self._manifest.write(b"\n")

    def _append(self, entry: dict) -> None:
        self._manifest.write((json.dumps(entry, separators=(",", ":")) + "\n").encode())
        # Flushed (not fsynced) per entry: the line survives the death of this process.
        self._manifest.flush()
        self.owned[entry["path"]] = entry

    def open_manifest(self) -> None:
        """Append to the folder's manifest (a new one if it has none) without preparing the
        folder: for a caller adding files to a folder it prepared earlier (rockdem.runner.stages'
        top-level summary)."""
        try:
            self._open_manifest(fresh=self.owned is None)
        except OSError as exc:
            raise self.os_error(exc, "write in it") from None

    def claim(self, rel: str) -> pathlib.Path:
        """Record that rockdem is about to write ``rel`` (before the file exists)."""
        self._append({"path": rel})
        return self.path / rel

    def record(self, rel: str, size: int | None = None, sha256: str | None = None) -> None:
        """Record the written file ``rel`` with its size and SHA-256 (computed if not given)."""
        if size is None or sha256 is None:
            size, sha256 = _sha256_file(self.path / rel)
        self._append({"path": rel, "size": size, "sha256": sha256})

    @contextlib.contextmanager
    def writing(self, rel: str) -> Iterator[pathlib.Path]:
        """Claim ``rel``, yield its path for an (atomic) writer, then record it."""
        path = self.claim(rel)
        yield path
        self.record(rel)

    def sync(self) -> None:
        """Make the manifest durable (at checkpoints and at the end)."""
        if self._manifest is not None:
            self._manifest.flush()
            os.fsync(self._manifest.fileno())

    def owns(self, rel: str) -> bool:
        return self.owned is not None and rel in self.owned

    # ------------------------------------------------------------------ before a run
    def prepare(self, *, resume: bool = False, overwrite: bool = False) -> pathlib.Path:
        """Get the folder ready for a run; return its path (with ``frames/`` in it).

        A new run removes the files the manifest lists (a previous run's outputs) and starts a
        new manifest; files rockdem did not write are never removed. A folder with files but
        no manifest, or with a foreign file under one of rockdem's output names, is refused
        unless ``overwrite``, which removes the files carrying rockdem's output names only.
        A resumed run keeps everything but the leftover temporaries of interrupted writes.

        Raises
        ------
        OutputError
            Refused folder (naming up to three of its foreign files), I/O errors.
        """
        try:
            names = _listing(self.path)
        except OSError as exc:
            raise self.os_error(exc, "list it") from None
        ours = {LOCK_FILE, MANIFEST_FILE}
        if resume:
            if self.owned is None:
                raise self.error(
                    f"has no rockdem manifest ({MANIFEST_FILE}): it was not written by this "
                    "rockdem, so there is nothing to resume; run without --resume"
                )
            try:
                self._remove([n for n in names if self._is_our_tmp(n)])
                self._open_manifest(fresh=False)
                (self.path / "frames").mkdir(exist_ok=True)
            except OSError as exc:
                raise self.os_error(exc, "write in it") from None
            return self.path
        owned = self.owned or {}
        frames = self.path / "frames"
        # A real frames/ folder is judged by its content (listed as "frames/<name>").
        candidates = [n for n in names if n not in ours and not (n == "frames" and frames.is_dir())]
        if self.owned is None:
            foreign = candidates
        else:
            foreign = [n for n in candidates if n not in owned and is_output_name(n)]
        if frames.is_symlink() or (frames.exists() and not frames.is_dir()):
            foreign.append("frames")
        if foreign and not overwrite:
            shown = ", ".join(repr(n) for n in foreign[:3])
            more = f" and {len(foreign) - 3} more" if len(foreign) > 3 else ""
            what = (
                "holds files rockdem did not write"
                if self.owned is None
                else "holds files under rockdem's output names that rockdem did not write"
            )
            raise self.error(
                f"{what} ({shown}{more}); choose an empty or new folder, or pass --overwrite "
                "(run(..., overwrite=True)) to let rockdem replace the files with its output "
                "names (other files are always kept)"
            )
        remove = [n for n in names if n in owned or self._is_our_tmp(n)]
        if overwrite:
            remove += [n for n in names if is_output_name(n) and n != "frames"]
        try:
            if frames.is_symlink() or (frames.exists() and not frames.is_dir()):
                frames.unlink()  # a link is unlinked, never followed
            self._remove(remove)
            self._open_manifest(fresh=True)
            frames.mkdir(exist_ok=True)
        except OSError as exc:
            raise self.os_error(exc, "clear its previous outputs") from None
        return self.path

    def _is_our_tmp(self, rel: str) -> bool:
        target = _tmp_target(rel)
        return target is not None and (
            is_output_name(target) or self.owns(target) or target == MANIFEST_FILE
        )

    def _remove(self, rels: Iterable[str]) -> None:
        for rel in dict.fromkeys(rels):
            p = self.path / rel
            # Regular files and links only (a link is removed, its target never touched): a
            # folder named like an output is not ours to delete.
            if p.is_symlink() or p.is_file():
                p.unlink(missing_ok=True)

    # ------------------------------------------------------------------ resume checks
    def check_recorded(self, rels: Iterable[str]) -> list[str]:
        """Problems of files that should hold what rockdem recorded (empty list: all good).

        Each listed file must be in the manifest with a size and hash, exist, and have that
        size and SHA-256.
        """
        missing, changed, unrecorded = [], [], []
        for rel in rels:
            e = (self.owned or {}).get(rel)
            p = self.path / rel
            if e is None or "sha256" not in e:
                unrecorded.append(rel)
            elif not p.is_file():
                missing.append(rel)
            elif p.stat().st_size != e["size"] or _sha256_file(p) != (e["size"], e["sha256"]):
                changed.append(rel)
        problems = []
        for what, items in (
            ("missing", missing),
            ("changed since they were written (size or SHA-256)", changed),
            ("not recorded in the manifest", unrecorded),
        ):
            if items:
                shown = ", ".join(repr(n) for n in items[:3])
                more = f" and {len(items) - 3} more" if len(items) > 3 else ""
                problems.append(f"{len(items)} file(s) {what}: {shown}{more}")
        return problems

    def remove_owned(self, rels: Iterable[str]) -> None:
        """Remove the listed files that the manifest says are rockdem's (others are kept)."""
        self._remove(r for r in rels if self.owns(r))

    def free_bytes(self) -> float | None:
        try:
            return float(shutil.disk_usage(self.path).free)
        except OSError:
            return None


def estimate_output_bytes(
    *,
    n_blocks: int,
    n_outline: int,
    n_fixed: int = 0,
    n_columns: int,
    n_records: int,
    n_frames: int,
    contacts: bool,
    name_chars: int,
) -> dict[str, float]:
    """Predicted size (bytes) of a run's history, frames and checkpoint.

    History rows are ``time,block,<n_columns values>`` with 17-digit numbers (~22 characters
    each for a moving block; a fixed block's row holds its two coordinates and zeros), within
    ~10 % for moving blocks (blocks at rest write shorter numbers, so this errs on the safe
    side). A block frame stores its outline points (3 × 8 bytes), their connectivity (8), per
    block an offset and a type (9) and ~11 + ``n_columns`` cell values (8 each),
    base64-encoded (× 4/3) before zlib, which gains little on float data, plus ~1.5 kB of XML:
    an upper bound within ~1.5×. A contact frame is taken as one contact per outline vertex
    with 14 values.

    Parameters
    ----------
    n_blocks, n_outline : int
        Blocks and outline vertices.
    n_fixed : int
        How many of the blocks are fixed.
    n_columns : int
        History columns after ``time,block``.
    n_records, n_frames : int
        Recorded times and frames.
    contacts : bool
        Contact frames written with the block frames.
    name_chars : int
        Total characters of the block names.

    Returns
    -------
    dict
        ``history``, ``frames``, ``checkpoint`` and ``total`` (bytes).
    """
    # time + comma, then per value ~21 digits and signs + comma; fixed: x, y and "0"s.
    row_chars = 8.0 + n_columns * 22.0
    fixed_chars = 8.0 + 2 * 20.0 + max(n_columns - 2, 0) * 2.0
    rows = (n_blocks - n_fixed) * row_chars + n_fixed * fixed_chars
    history = n_records * (rows + name_chars + n_blocks)
    block_frame = 4.0 / 3.0 * (n_outline * 32.0 + n_blocks * (9.0 + 8.0 * (11 + n_columns)))
    contact_frame = 4.0 / 3.0 * n_outline * (8.0 * 14 + 17.0) if contacts else 0.0
    frames = n_frames * (block_frame + contact_frame + 1500.0)
    checkpoint = 200.0 * n_blocks + 300.0 * n_outline
    return {
        "history": history,
        "frames": frames,
        "checkpoint": checkpoint,
        "total": history + frames + checkpoint,
    }
