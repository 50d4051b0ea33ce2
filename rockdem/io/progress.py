"""Terminal progress bar in simulated time, for long runs only."""

from __future__ import annotations

import math
import os
import sys
from types import TracebackType

__all__ = ["Progress"]

# Wall-clock seconds before the bar first appears: short runs, tests and scripted batches
# finish without any terminal output.
_DELAY_S = 3.0

_BAR_FORMAT = "{desc}: {percentage:3.0f}%|{bar}| t = {n:.4g}/{total:.4g} s [{elapsed}<{remaining}]"
# Without a known total (total_time == 0) tqdm cannot give a fraction.
_BAR_FORMAT_NO_TOTAL = "{desc}: t = {n:.4g} s [{elapsed}]"

#: Terminal width (columns) below which the bar is left out and only the figures are printed:
#: tqdm given a width of 0 (a terminal that reports no size) trims every line to nothing.
_MIN_COLUMNS = 20

#: Wall seconds between two bar updates requested from inside a solver's chunk loop (see
#: rockdem.runner.runner: the solver pauses at a chunk boundary, the bar is updated, the run goes
#: on).
UPDATE_EVERY_S = 0.5


class Progress:
    """Progress bar over simulated time, wrapping :class:`tqdm.tqdm`.

    The bar appears only if the run lasts longer than about 3 s of wall time, only when enabled
    (by default: when stderr is a terminal), and never when the environment variable ``CI`` is
    set (CI logs do not render carriage returns). It shows simulated time against the total
    in s. Use it as a context manager so that the bar is closed even if the run raises.

    Parameters
    ----------
    total_time : float
        Simulated end time in s (the bar's 100 %); 0 for an unknown or empty run.
    enabled : bool or None, default None
        Show the bar (subject to the delay and ``CI``); None means ``sys.stderr.isatty()``.
    description : str, default "rockdem"
        Label in front of the bar, e.g. the case name.

    Examples
    --------
    >>> with Progress(total_time=2.0, enabled=False) as progress:
    ...     for step in range(1, 201):
    ...         progress.update(step * 0.01)
    """

    def __init__(
        self, total_time: float, enabled: bool | None = None, description: str = "rockdem"
    ):
        total = float(total_time)
        if not math.isfinite(total) or total < 0:
            raise ValueError(f"Progress: total_time must be finite and >= 0, got {total_time!r}")
        self.total_time = total
        self._time = 0.0
        if enabled is None:
            enabled = _isatty(sys.stderr)
        # CI wins over an explicit enabled=True: a bar in a CI log is thousands of lines.
        self.enabled = bool(enabled) and "CI" not in os.environ
        self._bar = None
        if self.enabled:
            # Imported only when a bar may be shown, to keep "import rockdem" fast.
            from tqdm import tqdm

            self._bar = tqdm(
                total=total if total > 0 else None,
                desc=description,
                unit="s",
                delay=_DELAY_S,
                file=sys.stderr,
                leave=True,
                dynamic_ncols=True,
                bar_format=_BAR_FORMAT if total > 0 else _BAR_FORMAT_NO_TOTAL,
            )
            # tqdm replaces any dynamic_ncols it is given by its own reader, whose width 0
            # (a terminal reporting no size) becomes -1 and trims every line to nothing.
            self._bar.dynamic_ncols = _columns
            self._bar.ncols, self._bar.nrows = _columns(sys.stderr)

    @property
    def active(self) -> bool:
        """True when a bar may be shown (enabled and not closed): only then does the runner ask
        the solver to pause for updates between output events."""
        return self._bar is not None

    def update(self, time: float) -> None:
        """Advance the bar to simulated time `time`.

        Parameters
        ----------
        time : float
            Current simulated time in s. Values beyond ``total_time`` are shown as the total;
            a time earlier than the last one (e.g. after a restart) is ignored.
        """
        if self._bar is None:
            return
        t = float(time)
        if self.total_time > 0:
            t = min(t, self.total_time)
        if t > self._time:
            # tqdm counts increments, so pass the difference; then pin its counter to `t`
            # so that a million float additions do not drift from the true time.
            self._bar.update(t - self._time)
            self._bar.n = t
            self._time = t

    def close(self) -> None:
        """Close the bar (idempotent). Called automatically on leaving the ``with`` block."""
        if self._bar is not None:
            self._bar.close()
            self._bar = None

    def __enter__(self) -> Progress:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        # Close also on an exception, so the traceback starts on a fresh line instead of
        # being written over the bar; the exception itself propagates.
        self.close()


def _columns(stream) -> tuple[int | None, int | None]:
    """(columns, rows) for tqdm's ``dynamic_ncols``, read at every refresh: the terminal's
    width minus one, or 0 — tqdm's "figures only, no bar" — when the terminal is narrower than
    :data:`_MIN_COLUMNS` or reports a width of 0 (tqdm would trim every line to nothing)."""
    try:
        size = os.get_terminal_size(stream.fileno())
        cols, rows = size.columns, size.lines
    except (AttributeError, ValueError, OSError):
        cols, rows = int(os.environ.get("COLUMNS", "80") or 80), None
    return (cols - 1 if cols >= _MIN_COLUMNS else 0), rows


def _isatty(stream: object) -> bool:
    """``stream.isatty()``, False for streams without it (e.g. replaced by a test harness)."""
    try:
        return bool(stream.isatty())  # type: ignore[attr-defined]
    except (AttributeError, ValueError, OSError):
        return False
