"""Base acceleration records read from CSV files (``[[block]] motion = {record = ...}``).

A record is two comma-separated columns, time (s) and acceleration (m/s² or g, declared by the
scene). It becomes a piecewise-linear acceleration table of the driven-motion machinery
(:class:`rockdem.scene.Motion`), so a record and an equal ``acceleration`` table give identical
runs.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from rockdem.errors import SceneError

#: Accepted spellings of the acceleration unit and their factor to m/s² (None: times g).
RECORD_UNITS = {"m/s2": 1.0, "m/s^2": 1.0, "m/s²": 1.0, "g": None}


def read_record_csv(path, unit, g: float = 9.81, where: str = "motion"):
    """Read an acceleration record.

    Parameters
    ----------
    path : str or Path
        CSV file (UTF-8). Blank lines and lines starting with ``#`` are skipped; the first other
        line may be a header of two non-numeric names.
    unit : {"m/s2", "g"}
        Unit of the acceleration column (``"m/s^2"``, ``"m/s²"`` accepted for ``"m/s2"``).
    g : float
        m/s² of one g (for ``unit = "g"``).
    where : str
        Scene location of the ``record`` key, for the unit error.

    Returns
    -------
    time : (n,) float64, s — strictly increasing
    acceleration : (n,) float64, m/s²

    Raises
    ------
    SceneError
        Unknown unit, unreadable file, a line without exactly two numbers, a non-finite value,
        a time not after the previous one, or fewer than two samples; the message names the file
        and the line.
    """
    if unit not in RECORD_UNITS:
        raise SceneError(
            f"key 'unit' = {unit!r}; expected one of " + ", ".join(f'"{u}"' for u in RECORD_UNITS),
            where,
        )
    scale = RECORD_UNITS[unit] or float(g)
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as exc:
        raise SceneError(
            f"cannot read the acceleration record: {getattr(exc, 'strerror', None) or exc}",
            f"{where}.record {str(p)!r}",
        ) from None
    times, values, header_seen = [], [], False
    for k, raw in enumerate(text.splitlines(), 1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        loc = f"{p}, line {k}"
        fields = [f.strip() for f in line.split(",")]
        if len(fields) != 2:
            raise SceneError(
                f"{len(fields)} column(s) in {line!r}; expected 2: time (s), acceleration ({unit})",
                loc,
            )
        numeric = [_is_number(f) for f in fields]
        if not any(numeric) and not times and not header_seen:
            header_seen = True
            continue
        if not all(numeric):
            col = "time" if not numeric[0] else "acceleration"
            raise SceneError(f"{col} value {fields[numeric.index(False)]!r} is not a number", loc)
        t, a = float(fields[0]), float(fields[1])
        if not (math.isfinite(t) and math.isfinite(a)):
            raise SceneError(f"non-finite value in {line!r}", loc)
        if times and not t > times[-1]:
            raise SceneError(
                f"time {t:g} s is not after the previous sample's {times[-1]:g} s; times must "
                "be strictly increasing",
                loc,
            )
        times.append(t)
        values.append(a * scale if scale != 1.0 else a)
    if len(times) < 2:
        raise SceneError(f"{len(times)} sample(s); expected at least 2", str(p))
    return np.array(times), np.array(values)


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True
