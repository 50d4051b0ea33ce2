"""Base acceleration records read from CSV files (``[[block]] motion = {record = ...}``).

A record is two comma-separated columns, time (s) and acceleration (m/s² or g, declared by the
scene). It becomes a piecewise-linear acceleration table of the driven-motion machinery
(:class:`rockdem.scene.scene.Motion`), so a record and an equal ``acceleration`` table give
identical runs.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np

from rockdem.core.errors import SceneError
from rockdem.io.files import MAX_RECORD_BYTES, read_input_file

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
        Unknown unit, unreadable file (missing, not a regular file, larger than
        :data:`~rockdem.io.files.MAX_RECORD_BYTES`, not UTF-8), a line without exactly two
        decimal numbers, a non-finite value, a time not after the previous one, or fewer than
        two samples; the message names the file and the line, never the file's content.
    """
    if unit not in RECORD_UNITS:
        raise SceneError(
            f"key 'unit' = {unit!r}; expected one of " + ", ".join(f'"{u}"' for u in RECORD_UNITS),
            where,
        )
    scale = RECORD_UNITS[unit] or float(g)
    p = Path(path)
    loc = f"{where}.record {str(p)!r}"
    data = read_input_file(p, MAX_RECORD_BYTES, "the acceleration record", loc)
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError:
        raise SceneError(
            "the acceleration record is not UTF-8 text; expected a CSV file",
            loc,
        ) from None
    # The file's content is never quoted in a message: a record path may name a file that is
    # not a record at all (and not meant to be shown), so errors give the line and column only.
    times, values, header_seen = [], [], False
    for k, raw in enumerate(text.splitlines(), 1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        loc = f"{p}, line {k}"
        fields = [f.strip() for f in line.split(",")]
        if len(fields) != 2:
            raise SceneError(
                f"{len(fields)} column(s); expected 2: time (s), acceleration ({unit})", loc
            )
        numeric = [_is_number(f) for f in fields]
        if not any(numeric) and not times and not header_seen:
            header_seen = True
            continue
        if not all(numeric):
            col = "time" if not numeric[0] else "acceleration"
            raise SceneError(
                f"the {col} (column {numeric.index(False) + 1}) is not a decimal number such "
                "as 0.01 or -2.5e-3",
                loc,
            )
        t, a = float(fields[0]), float(fields[1])
        if not (math.isfinite(t) and math.isfinite(a)):
            raise SceneError("a value is too large (not a finite number)", loc)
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


# A plain decimal number (ASCII digits, optional exponent): Python's float() also accepts
# "1_0" (= 10), "nan", "inf" and non-ASCII digits, none of which a record should contain.
_NUMBER = re.compile(r"[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?")


def _is_number(text: str) -> bool:
    return _NUMBER.fullmatch(text) is not None
