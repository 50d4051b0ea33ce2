"""Say so when numba compiles rockdem's kernels (the first run after installing or changing
rockdem), instead of being silent for a minute or two.

numba broadcasts a ``"numba:compile"`` event for every function it compiles, and only then:
a function loaded from the on-disk cache (every later run) sends none. :class:`CompileNotice`
listens for those events while a command runs: at the first one it prints one line to stderr,
``compiling kernels (first run only, about 1-2 min; cache: DIR)...``, then a progress line with
the number of functions compiled and the elapsed time at most every :data:`EVERY_S` seconds,
and, when the command ends, how long the compilation took. A command whose kernels are all in
the cache prints nothing.
"""

from __future__ import annotations

import sys
import time

from numba.core import event

#: Wall seconds between two progress lines while compiling.
EVERY_S = 10.0

#: The first line, printed once; ``{cache}`` is the cache folder.
HEADER = "compiling kernels (first run only, about 1-2 min; cache: {cache})..."


class CompileNotice(event.Listener):
    """Context manager: report numba compilations on ``stream`` (default stderr).

    Attributes
    ----------
    compiled : int
        Functions compiled so far (each top-level kernel and every function it calls that was
        not compiled yet count one each).
    seconds : float
        Wall time from the first compilation to the last one's end, s.
    """

    def __init__(self, stream=None, every_s: float = EVERY_S):
        self.stream = stream
        self.every_s = float(every_s)
        self.compiled = 0
        self.seconds = 0.0
        self._t0: float | None = None
        self._last = 0.0
        self._ctx = None

    def _write(self, text: str) -> None:
        stream = self.stream if self.stream is not None else sys.stderr
        try:
            print(text, file=stream, flush=True)
        except (OSError, ValueError):  # a closed or broken stream must not stop the run
            pass

    def on_start(self, ev) -> None:
        now = time.perf_counter()
        if self._t0 is None:
            import numba

            self._t0 = self._last = now
            self._write(HEADER.format(cache=numba.config.CACHE_DIR or "numba's default"))

    def on_end(self, ev) -> None:
        self.compiled += 1
        now = time.perf_counter()
        self.seconds = now - self._t0
        if now - self._last >= self.every_s:
            self._last = now
            self._write(f"  ... {self.compiled} functions compiled ({self.seconds:.0f} s)")

    def __enter__(self) -> CompileNotice:
        event.register("numba:compile", self)
        return self

    def __exit__(self, *exc) -> None:
        event.unregister("numba:compile", self)
        if self.compiled:
            self._write(
                f"  kernels compiled: {self.compiled} functions in {self.seconds:.0f} s "
                "(cached: later runs start at once)"
            )
