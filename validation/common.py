"""Shared helpers of the validation scripts: checks, aligned tables and the exit code.

A validation script builds :class:`Check` rows (case, expected, obtained, tolerance), prints
them with :func:`print_table` and returns :func:`exit_code` from its ``main``: 0 when every
*gating* row is within its tolerance, 1 otherwise. Rows with ``gate=False`` are diagnostics
(variants built to explain a result); they are printed with their own pass/fail in brackets and
never change the exit code, so a diagnostic can show a failure without hiding a gating one.

Tolerance kinds
---------------
``rel``  |obtained − expected| / |expected| ≤ tolerance (printed in %)
``abs``  |obtained − expected| ≤ tolerance (in the row's unit, or ``err_unit`` × ``err_scale``)
``max``  |obtained| < tolerance: an upper bound (creep of a block that must stick)
``info`` no tolerance: the row reports a number (e.g. a threshold found by bisection)
"""

from __future__ import annotations

import math
import sys
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

KINDS = ("rel", "abs", "max", "info")


@dataclass
class Check:
    """One row of a validation table.

    Attributes
    ----------
    case : str
        What was run, e.g. ``"30/20 d(1 s)"``.
    expected, obtained : float
        Reference value and the value measured, in ``unit``.
    tolerance : float or None
        Meaning set by ``kind`` (fraction for ``rel``, ``unit`` for ``abs`` and ``max``).
    kind : str
        One of :data:`KINDS`.
    unit : str
        Unit of ``expected`` and ``obtained`` (display only).
    err_unit, err_scale : str, float
        Unit in which an ``abs``/``max`` error and its tolerance are printed (value × scale),
        e.g. ``"mm"``, ``1e3`` for rows in metres. Default: ``unit``, 1.
    gate : bool
        Counts towards the exit code (False: diagnostic row).
    extra : dict
        Additional columns (steps, wall time, Δt/Δt_crit, ...), printed in insertion order.
    note : str
        Printed under the table, keyed by the row number.
    """

    case: str
    expected: float
    obtained: float
    tolerance: float | None
    kind: str = "rel"
    unit: str = ""
    err_unit: str | None = None
    err_scale: float = 1.0
    gate: bool = True
    extra: dict = field(default_factory=dict)
    note: str = ""

    def __post_init__(self):
        if self.kind not in KINDS:
            raise ValueError(f"kind {self.kind!r}; expected one of {KINDS}")
        if self.kind != "info" and (self.tolerance is None or not self.tolerance > 0):
            raise ValueError(f"{self.case}: a '{self.kind}' row needs a tolerance > 0")
        if self.kind == "rel" and self.expected == 0.0:
            raise ValueError(f"{self.case}: relative error of an expected value 0")

    @property
    def error(self) -> float:
        """Signed error: relative (rel), absolute (abs), the bounded value itself (max)."""
        if self.kind == "rel":
            return (self.obtained - self.expected) / abs(self.expected)
        if self.kind == "max":
            return abs(self.obtained)
        return self.obtained - self.expected

    @property
    def passed(self) -> bool | None:
        """Within tolerance (None for info rows). A NaN result never passes."""
        if self.kind == "info":
            return None
        if not math.isfinite(self.obtained):
            return False
        # bool(): with a numpy obtained value the comparison is a numpy.bool_, and the counts
        # below test `passed is False` (a failing row would have been counted as passing).
        if self.kind == "max":
            return bool(abs(self.obtained) < self.tolerance)
        return bool(abs(self.error) <= self.tolerance)

    @property
    def status(self) -> str:
        p = self.passed
        if p is None:
            return "info"
        word = "pass" if p else "FAIL"
        return word if self.gate else f"({word.lower() if p else word})"

    # -- display ------------------------------------------------------------------------
    def _eu(self) -> str:
        return self.err_unit if self.err_unit is not None else self.unit

    def error_text(self) -> str:
        if self.kind == "info":
            return "-"
        if self.kind == "rel":
            return f"{100.0 * self.error:+.4f} %"
        e = self.error * self.err_scale
        sign = "" if self.kind == "max" else "+"
        return f"{e:{sign}.3g} {self._eu()}".rstrip()

    def tolerance_text(self) -> str:
        if self.kind == "info":
            return "-"
        if self.kind == "rel":
            return f"<= {100.0 * self.tolerance:g} %"
        t = self.tolerance * self.err_scale
        op = "<" if self.kind == "max" else "<= ±"
        return f"{op}{t:g} {self._eu()}".rstrip().replace("<= ±", "±")


def fmt(value, digits: int = 6) -> str:
    """Compact text of a table cell: floats to ``digits`` significant figures."""
    if value is None:
        return ""
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if not math.isfinite(value):
            return str(value)
        if value == 0.0:
            return "0"
        a = abs(value)
        if 1e-3 <= a < 1e6:
            return f"{value:.{digits}g}"
        return f"{value:.{max(digits - 3, 2)}e}"
    return str(value)


def _render(headers: Sequence[str], rows: Sequence[Sequence[str]], right: set[int]) -> str:
    widths = [len(h) for h in headers]
    for r in rows:
        for k, cell in enumerate(r):
            widths[k] = max(widths[k], len(cell))

    def line(cells):
        out = []
        for k, cell in enumerate(cells):
            out.append(cell.rjust(widths[k]) if k in right else cell.ljust(widths[k]))
        return "  ".join(out).rstrip()

    rule = "  ".join("-" * w for w in widths)
    return "\n".join([line(headers), rule] + [line(r) for r in rows])


def table_text(title: str, checks: Sequence[Check], legend: str = "") -> str:
    """The table of ``checks`` as text: case, expected, obtained, error, tolerance, pass, extras."""
    extra_keys: list[str] = []
    for c in checks:
        for k in c.extra:
            if k not in extra_keys:
                extra_keys.append(k)
    headers = ["#", "case", "expected", "obtained", "unit", "error", "tolerance", "pass"]
    headers += extra_keys
    rows = []
    notes = []
    for i, c in enumerate(checks, 1):
        row = [
            str(i),
            c.case,
            fmt(c.expected),
            fmt(c.obtained),
            c.unit,
            c.error_text(),
            c.tolerance_text(),
            c.status,
        ]
        row += [fmt(c.extra.get(k)) for k in extra_keys]
        rows.append(row)
        if c.note:
            notes.append(f"  [{i}] {c.note}")
    right = {0, 2, 3, 5} | set(range(8, len(headers)))
    out = [title, "=" * len(title), _render(headers, rows, right)]
    if notes:
        out.append("notes:")
        out += notes
    if legend:
        out.append(legend)
    return "\n".join(out)


def print_table(title: str, checks: Sequence[Check], legend: str = "", file=None) -> None:
    """Print :func:`table_text` followed by a blank line (to ``file``, default stdout)."""
    print(table_text(title, checks, legend), file=file or sys.stdout)
    print(file=file or sys.stdout, flush=True)


def failures(checks: Iterable[Check]) -> list[Check]:
    """Gating rows outside their tolerance."""
    return [c for c in checks if c.gate and c.passed is False]


def exit_code(checks: Iterable[Check]) -> int:
    """0 if every gating row passes, else 1."""
    return 1 if failures(checks) else 0


def print_verdict(checks: Sequence[Check], name: str, file=None) -> int:
    """Print the counts of passed / failed gating rows and diagnostics; return the exit code."""
    f = file or sys.stdout
    gating = [c for c in checks if c.gate and c.passed is not None]
    bad = failures(checks)
    diag_bad = [c for c in checks if not c.gate and c.passed is False]
    print(
        f"{name}: {len(gating) - len(bad)}/{len(gating)} gating rows within tolerance"
        + (f"; {len(diag_bad)} diagnostic row(s) outside their tolerance" if diag_bad else ""),
        file=f,
    )
    for c in bad:
        print(
            f"  FAIL {c.case}: expected {fmt(c.expected)} {c.unit}, obtained {fmt(c.obtained)} "
            f"{c.unit}, error {c.error_text()} (tolerance {c.tolerance_text()})",
            file=f,
        )
    f.flush()
    return exit_code(checks)


__all__ = [
    "Check",
    "exit_code",
    "failures",
    "fmt",
    "print_table",
    "print_verdict",
    "table_text",
]
