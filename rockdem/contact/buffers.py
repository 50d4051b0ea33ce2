"""Fixed-capacity contact and pair buffers; Python grows them between chunks of steps.

Kernels never resize: they report how many rows they needed, and the driver reallocates (with
headroom) and repeats the interrupted step. Two contact buffers alternate each step (the new
detection is written into one while the previous step's history is read from the other).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rockdem.core.layout import N_CFLAG, N_CGEO, N_CHIST, N_CINT


@dataclass
class ContactBuffer:
    """One set of contact arrays (see :mod:`rockdem.core.layout`)."""

    cint: np.ndarray
    cgeo: np.ndarray
    chist: np.ndarray
    cflag: np.ndarray

    @classmethod
    def empty(cls, capacity: int) -> ContactBuffer:
        return cls(
            cint=np.zeros((capacity, N_CINT), np.int64),
            cgeo=np.zeros((capacity, N_CGEO)),
            chist=np.zeros((capacity, N_CHIST)),
            cflag=np.zeros((capacity, N_CFLAG), np.int8),
        )

    @property
    def capacity(self) -> int:
        return self.cint.shape[0]

    def grown(self, needed: int, n_valid: int) -> ContactBuffer:
        """A larger buffer (1.5 × needed) holding a copy of the first ``n_valid`` rows."""
        new = ContactBuffer.empty(max(int(1.5 * needed) + 16, self.capacity))
        for name in ("cint", "cgeo", "chist", "cflag"):
            getattr(new, name)[:n_valid] = getattr(self, name)[:n_valid]
        return new

    def arrays(self) -> tuple:
        return self.cint, self.cgeo, self.chist, self.cflag
