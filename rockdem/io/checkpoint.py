"""Checkpoints for exact restart, the scene fingerprint they are tied to, and the history file
that grows with the run.

A checkpoint is one uncompressed NumPy archive, ``<out>/checkpoint.npz``, replaced atomically
(:func:`rockdem.io.atomic.atomic_savez`) each time; it is read without pickling. Its keys:

``meta.*``
    ``format`` ("rockdem-checkpoint"), ``format_version``, ``rockdem_version``, ``method``
    (solver), ``scene_sha256`` and ``scene`` (the canonical scene text the hash is taken of).
``run.*``
    Output cursors and run bookkeeping written by the runner: ``next_event`` (index of the
    output event being advanced to), ``n_records`` and ``history_bytes`` / ``history_sha256``
    (the history file's valid prefix), ``frame_times``, ``finished``, ``status``, ``message``,
    ``checkpoints`` (count), ``wall_s``.
``solver.*``
    Whatever ``solver.checkpoint_state()`` returned (arrays and scalars); given back to
    ``solver.restore_state()``.

Scene fingerprint. A checkpoint may only be continued by the scene it was written for. The
fingerprint is the SHA-256 of a canonical JSON text of the validated
:class:`~rockdem.scene.scene.Scene`
(every table and key, defaults filled in, floats written exactly, dictionaries sorted), together
with the rockdem version. Hashing the content rather than the file bytes means that comments,
formatting, key order, moving or renaming the file, or writing the same scene in Python do not
invalidate a checkpoint, while any change of a value does — including ones that only change
outputs (intervals, frames with contacts), because a resumed run must give the very files the
uninterrupted run gives. Left out: ``source`` (the file name), ``[output] checkpoint`` (how
often to checkpoint changes nothing in the results), ``[output] figure`` (drawn once, at the
end), ``[output] max_output_gb`` (a limit, not a result) and ``motion.record`` (the record's
path depends on the working directory; its samples, the ``acceleration`` table read from it,
are hashed). The rockdem
version is part of the check because a bit-for-bit continuation needs the same kernels. The
canonical text is stored too, so that a refusal can say which table and key changed.

History file. During a run the history rows are appended to ``history.partial.csv`` (the very
bytes :func:`rockdem.io.results.write_history_csv` would write), flushed and fsynced at every
checkpoint, whose ``history_bytes`` and ``history_sha256`` mark the valid prefix; at the end it
is renamed to ``history.csv`` (atomic). A killed run therefore keeps its history up to at least
the last checkpoint, formatting costs O(new rows) per checkpoint, and ``--resume`` truncates the
file back to the checkpoint's prefix and continues appending.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import os
import pathlib
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from rockdem.core.errors import RockdemError, SceneError
from rockdem.core.version import __version__
from rockdem.io.atomic import _fsync_dir, atomic_savez
from rockdem.io.results import (
    _CHUNK_ROWS,
    _FLOAT_FMT,
    _TIME_MARK,
    _csv_field,
    _row_template,
    read_history_csv,
)

__all__ = [
    "CHECKPOINT_FILE",
    "FORMAT_VERSION",
    "HISTORY_FILE",
    "HISTORY_PARTIAL",
    "Checkpoint",
    "HistoryAppender",
    "check_checkpoint",
    "read_checkpoint",
    "scene_fingerprint",
    "write_checkpoint",
]

CHECKPOINT_FILE = "checkpoint.npz"
HISTORY_FILE = "history.csv"
HISTORY_PARTIAL = "history.partial.csv"
FORMAT = "rockdem-checkpoint"
FORMAT_VERSION = 1

# Keys every checkpoint holds besides the solver state (which the solver checks itself).
META_KEYS = ("format", "format_version", "rockdem_version", "method", "scene_sha256", "scene")
RUN_KEYS = (
    "next_event", "n_records", "history_bytes", "history_sha256", "frame_times", "finished",
    "status", "message", "checkpoints",
)  # fmt: skip

# Scene attributes left out of the fingerprint (see the module docstring).
# ``Motion.record`` is the path of a record file, which depends on the working directory; the
# record's samples (its ``acceleration`` table) are hashed instead. ``max_output_gb`` only
# limits what may be written. ``stages`` is hashed by rockdem.runner.stages itself, per stage (the
# stages up to that one), so a scene without stages keeps its fingerprint.
_UNHASHED = {
    ("Scene", "source"),
    ("Output", "checkpoint"),
    ("Output", "figure"),
    ("Output", "max_output_gb"),
    ("Motion", "record"),
    ("Scene", "stages"),
}
# Scene attribute -> how the scene file spells the table (for messages).
_TABLE_NAMES = {
    "scene": "[scene]",
    "materials": "[[material]]",
    "joints": "[[joint]]",
    "blocks": "[[block]]",
    "domain": "[domain]",
    "jointsets": "[[jointset]]",
    "contact": "[contact]",
    "solver": "[solver]",
    "output": "[output]",
    "stages": "[[stage]]",
}


# --------------------------------------------------------------------------- fingerprint
def _canonical(obj: Any) -> Any:
    """JSON-ready canonical form of scene data (dataclasses by field, tuples as lists)."""
    # Most values are numbers (vertices): test the cheap cases first.
    t = type(obj)
    if t is float:
        # repr round-trips exactly; non-finite values cannot pass validation but stay stable.
        return obj if math.isfinite(obj) else repr(obj)
    if t is int or t is str or t is bool or obj is None:
        return obj
    if t is tuple or t is list:
        if all(type(v) is float and math.isfinite(v) for v in obj):
            return list(obj)  # a point or a table row
        return [_canonical(v) for v in obj]
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        cls = t.__name__
        return {
            f.name: _canonical(getattr(obj, f.name))
            for f in dataclasses.fields(obj)
            if f.compare and (cls, f.name) not in _UNHASHED
        }
    if isinstance(obj, np.ndarray):
        return _canonical(obj.tolist())
    if isinstance(obj, np.generic):
        return _canonical(obj.item())
    if isinstance(obj, Mapping):
        return {str(k): _canonical(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_canonical(v) for v in obj]
    if isinstance(obj, float):
        return _canonical(float(obj))
    return obj


def scene_fingerprint(scene) -> tuple[str, str]:
    """SHA-256 (hex) of the scene's canonical content plus the rockdem version, and that text.

    Parameters
    ----------
    scene : Scene
        A validated scene.

    Returns
    -------
    digest : str
    text : str
        Canonical JSON of the scene (without ``source``, ``[output] checkpoint`` and
        ``figure``).
    """
    text = json.dumps(_canonical(scene), sort_keys=True, separators=(",", ":"), allow_nan=False)
    digest = hashlib.sha256(f"rockdem {__version__}\n{text}".encode()).hexdigest()
    return digest, text


def _short(value: Any, limit: int = 60) -> str:
    text = json.dumps(value, sort_keys=True)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _diff(a: Any, b: Any, path: tuple) -> list[tuple[tuple, Any, Any]]:
    """(path, old, new) of every differing leaf; lists of equal length element by element."""
    if a == b:
        return []
    if isinstance(a, dict) and isinstance(b, dict):
        out = []
        for key in sorted(set(a) | set(b)):
            # Law parameters are keys of the [[joint]] table itself in the scene file.
            sub = path if key == "params" else (*path, key)
            out += _diff(a.get(key), b.get(key), sub)
        return out
    if isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
        out = []
        for k, (x, y) in enumerate(zip(a, b, strict=True)):
            name = y.get("name") if isinstance(y, dict) else None
            out += _diff(x, y, (*path, repr(name) if isinstance(name, str) else f"[{k}]"))
        return out
    return [(path, a, b)]


def _scene_changes(old_text: str, new_text: str, limit: int = 4) -> list[str]:
    """Human-readable differences between two canonical scene texts (tables and keys)."""
    try:
        old, new = json.loads(old_text), json.loads(new_text)
    except ValueError:
        return []
    changes = []
    for path, a, b in _diff(old, new, ()):
        if not path:
            changes.append("the scene")
            continue
        head = _TABLE_NAMES.get(path[0], path[0])
        rest = " ".join(str(p) for p in path[1:])
        where = f"{head} {rest}".replace(" [", "[").strip()
        changes.append(f"{where}: {_short(a)} -> {_short(b)}")
    if len(changes) > limit:
        changes = changes[:limit] + [f"... ({len(changes) - limit} more)"]
    return changes


# --------------------------------------------------------------------------- files
@dataclasses.dataclass
class Checkpoint:
    """A checkpoint read back: ``meta``, ``run`` and ``solver`` parts (see the module docs).

    Scalars are Python objects, arrays NumPy arrays; ``solver`` goes to
    ``solver.restore_state``.
    """

    path: pathlib.Path
    meta: dict
    run: dict
    solver: dict


def _pack(prefix: str, values: Mapping[str, Any]) -> dict[str, np.ndarray]:
    out = {}
    for key, value in values.items():
        a = np.asarray(value)
        if a.dtype == object:
            raise TypeError(f"checkpoint value {prefix}{key} is not numeric or text: {value!r}")
        out[prefix + key] = a
    return out


def write_checkpoint(
    path: str | os.PathLike,
    *,
    fingerprint: tuple[str, str],
    method: str,
    run: Mapping[str, Any],
    solver: Mapping[str, Any],
) -> None:
    """Write a checkpoint atomically (a crash leaves the previous one intact).

    Parameters
    ----------
    path : str or os.PathLike
        ``<out>/checkpoint.npz``.
    fingerprint : (str, str)
        From :func:`scene_fingerprint`.
    method : str
        Solver method name.
    run, solver : mapping of str to array or scalar
        Runner cursors and ``solver.checkpoint_state()``.
    """
    meta = {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "rockdem_version": __version__,
        "method": method,
        "scene_sha256": fingerprint[0],
        "scene": fingerprint[1],
    }
    atomic_savez(path, **_pack("meta.", meta), **_pack("run.", run), **_pack("solver.", solver))


def _unpack(a: np.ndarray) -> Any:
    return a.item() if a.ndim == 0 else a


def read_checkpoint(path: str | os.PathLike, where: str | None = None) -> Checkpoint:
    """Read a checkpoint written by :func:`write_checkpoint`.

    Parameters
    ----------
    path : path
        ``<out>/checkpoint.npz``.
    where : str, optional
        The scene file, prefixed to the error messages (``<file>: --resume: ...``).

    Raises
    ------
    RockdemError
        If the file is missing, unreadable or not a rockdem checkpoint.
    """
    try:
        return _read_checkpoint(pathlib.Path(path))
    except RockdemError as err:
        if where is None:
            raise
        raise SceneError(str(err), f"{where}: --resume") from None


def _read_checkpoint(path: pathlib.Path) -> Checkpoint:
    if not path.is_file():
        raise RockdemError(
            f"no checkpoint {str(path)!r} to resume from; run without --resume to start the run"
        )
    parts: dict[str, dict] = {"meta": {}, "run": {}, "solver": {}}
    try:
        with np.load(path, allow_pickle=False) as z:
            for key in z.files:
                prefix, _, name = key.partition(".")
                if prefix in parts:
                    parts[prefix][name] = _unpack(z[key])
    except Exception as exc:  # noqa: BLE001 - any damage (BadZipFile, CRC, zlib, header) is one message
        raise RockdemError(
            f"checkpoint {str(path)!r} cannot be read ({type(exc).__name__}: "
            f"{str(exc)[:80]}); it is truncated or damaged: run without --resume to start over"
        ) from None
    meta = parts["meta"]
    if meta.get("format") != FORMAT:
        raise RockdemError(f"{str(path)!r} is not a rockdem checkpoint")
    if meta.get("format_version") != FORMAT_VERSION:
        raise RockdemError(
            f"checkpoint {str(path)!r} has format version {meta.get('format_version')}, this "
            f"rockdem reads version {FORMAT_VERSION}; run without --resume to start over"
        )
    missing = [f"meta.{k}" for k in META_KEYS if k not in meta]
    missing += [f"run.{k}" for k in RUN_KEYS if k not in parts["run"]]
    if missing:
        raise RockdemError(
            f"checkpoint {str(path)!r} is incomplete: it has no {', '.join(missing[:4])}"
            f"{' ...' if len(missing) > 4 else ''}; run without --resume to start over"
        )
    return Checkpoint(path=path, meta=meta, run=parts["run"], solver=parts["solver"])


def check_checkpoint(ckpt: Checkpoint, fingerprint: tuple[str, str], method: str, source=None):
    """Refuse a checkpoint written by another rockdem version, solver or scene.

    Raises
    ------
    SceneError
        Naming the checkpoint, what differs (version, solver, or the tables and keys of the
        scene that changed) and what to do.
    """
    where = f"{source}: " if source else ""
    hint = "restore the scene it was written for, or run without --resume to start over"
    version = ckpt.meta.get("rockdem_version")
    if version != __version__:
        raise SceneError(
            f"checkpoint {str(ckpt.path)!r} was written by rockdem {version}, this is rockdem "
            f"{__version__}; a continuation would not be exact: run without --resume",
            f"{where}--resume",
        )
    if ckpt.meta.get("method") != method:
        raise SceneError(
            f"checkpoint {str(ckpt.path)!r} is of solver '{ckpt.meta.get('method')}', the "
            f"scene uses '{method}'; {hint}",
            f"{where}--resume",
        )
    if ckpt.meta.get("scene_sha256") != fingerprint[0]:
        changes = _scene_changes(str(ckpt.meta.get("scene", "")), fingerprint[1])
        what = "; ".join(changes) if changes else "its content differs"
        raise SceneError(
            f"checkpoint {str(ckpt.path)!r} was written for a different scene ({what}); {hint}",
            f"{where}--resume",
        )


# --------------------------------------------------------------------------- history file
class HistoryAppender:
    """Append history rows to ``history.partial.csv``; publish it as ``history.csv`` at the end.

    The bytes are exactly those of :func:`rockdem.io.results.write_history_csv` for the same
    data. :meth:`sync` makes the rows written so far durable and returns the prefix length and
    its SHA-256 for a checkpoint.

    Parameters
    ----------
    folder : path
        Output folder.
    names : sequence of str
        Block names (unique, printable: validated with the scene).
    columns : sequence of str
        Column names after ``time,block``.
    """

    def __init__(self, folder: str | os.PathLike, names: Sequence[str], columns: Sequence[str]):
        self.folder = pathlib.Path(folder)
        self.partial = self.folder / HISTORY_PARTIAL
        self.final = self.folder / HISTORY_FILE
        self.columns = list(columns)
        self.n_blocks = len(names)
        names = [str(n) for n in names]
        self._chunks = [
            (s, min(s + _CHUNK_ROWS, len(names))) for s in range(0, len(names), _CHUNK_ROWS)
        ]
        self._templates = [_row_template(names[s:e], len(self.columns)) for s, e in self._chunks]
        self._header = ",".join(["time", "block"] + [_csv_field(c) for c in self.columns]) + "\n"
        self._file = None
        self._sha = hashlib.sha256()

    def _write(self, data: bytes) -> None:
        self._file.write(data)
        self._sha.update(data)

    def start(self) -> None:
        """Start a new file (replacing any partial file) with the header."""
        self._file = open(self.partial, "wb")  # noqa: SIM115 - kept open for the run
        self._sha = hashlib.sha256()
        self._write(self._header.encode())

    def resume(self, n_bytes: int, sha256: str, n_records: int):
        """Reopen the history of an interrupted run at a checkpoint's prefix.

        Returns
        -------
        times, columns
            The rows recorded up to the checkpoint, read back bit for bit.

        Raises
        ------
        RockdemError
            If the history file is missing, shorter than the prefix or its prefix changed.
        """
        # A killed run left the partial file; a finished one its history.csv.
        source = self.partial if self.partial.exists() else self.final
        if not source.exists():
            raise RockdemError(
                f"cannot resume: the checkpoint's history file {str(self.partial)!r} is "
                "missing; run without --resume to start over"
            )
        size = source.stat().st_size
        sha = hashlib.sha256()
        with open(source, "rb") as f:
            left = n_bytes
            while left > 0:
                block = f.read(min(left, 1 << 24))
                if not block:
                    break
                sha.update(block)
                left -= len(block)
        if size < n_bytes or sha.hexdigest() != sha256:
            raise RockdemError(
                f"cannot resume: {str(source)!r} does not hold the history the checkpoint "
                "was written with (changed or truncated); run without --resume to start over"
            )
        if source != self.partial:
            os.replace(source, self.partial)
        with open(self.partial, "r+b") as f:
            f.truncate(n_bytes)
            f.flush()
            os.fsync(f.fileno())
        times, names, cols = read_history_csv(self.partial)
        if len(times) != n_records or (n_records and len(names) != self.n_blocks):
            raise RockdemError(
                f"cannot resume: {str(self.partial)!r} holds {len(times)} records, the "
                f"checkpoint {n_records}; run without --resume to start over"
            )
        self._file = open(self.partial, "ab")  # noqa: SIM115 - kept open for the run
        self._sha = sha
        return times, cols

    def append(self, t: float, values: Mapping[str, np.ndarray]) -> None:
        """Append the rows of one recorded time (``values[column]`` of shape (n_blocks,))."""
        data = np.empty((self.n_blocks, len(self.columns)))
        for k, c in enumerate(self.columns):
            data[:, k] = values[c]
        t_str = _FLOAT_FMT % t
        parts = []
        for (s, e), tmpl in zip(self._chunks, self._templates, strict=True):
            parts.append(tmpl.replace(_TIME_MARK, t_str) % tuple(data[s:e].ravel().tolist()))
        self._write("".join(parts).encode())

    def sync(self) -> tuple[int, str]:
        """Flush and fsync; return (bytes written, SHA-256 of them)."""
        self._file.flush()
        os.fsync(self._file.fileno())
        return self._file.tell(), self._sha.copy().hexdigest()

    def publish(self) -> tuple[int, str]:
        """Make the file durable and rename it to ``history.csv`` (atomic); return its size
        and SHA-256."""
        n_bytes, sha = self.sync()
        self._file.close()
        self._file = None
        os.replace(self.partial, self.final)
        _fsync_dir(self.folder)
        return n_bytes, sha

    def close(self) -> None:
        """Close without publishing (the partial file stays for a later --resume)."""
        if self._file is not None:
            self._file.close()
            self._file = None
