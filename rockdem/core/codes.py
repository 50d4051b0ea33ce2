"""Integer codes that cross module boundaries, defined once.

Solver status — what a compiled chunk of steps (and ``Solver.advance``) returns. Every solver
uses these values; the runner reads them without knowing the method:

``OK``                 the chunk reached its target time
``CONTACT_OVERFLOW``   the contact arrays were full (the driver grows them and repeats the chunk)
``PAIR_OVERFLOW``      the broad-phase pair buffer was full (grown, chunk repeated)
``SCRATCH_OVERFLOW``   a scratch buffer of the narrow phase was full (grown, chunk repeated)
``UNSTABLE_NAN``       a non-finite position, velocity or force
``UNSTABLE_OVERLAP``   a contact overlap beyond the runaway limit
``NO_LAW``             a contact formed between pieces with no joint law for the pair
``EQUILIBRIUM``        the run stopped at the requested static equilibrium
``UNSTABLE_ENERGY``    runaway kinetic energy
``PAUSED``             stopped early at a step where the checkpoint state is exact (pause step or
                       wall-clock deadline); ``advance`` again with the same target continues
``UNSTABLE_OCI``       DDA: the open–close iteration still changes contacts after the last Δt cut

Block kinds — ``Blocks.kind`` (n_blocks,) int64: ``FREE`` moves under its forces, ``FIXED`` never
moves, ``DRIVEN`` follows a prescribed velocity (``[[motion]]``).
"""

from __future__ import annotations

OK = 0
CONTACT_OVERFLOW = 1
PAIR_OVERFLOW = 2
SCRATCH_OVERFLOW = 3
UNSTABLE_NAN = 4
UNSTABLE_OVERLAP = 5
NO_LAW = 6
EQUILIBRIUM = 7
UNSTABLE_ENERGY = 8
PAUSED = 9
UNSTABLE_OCI = 10

FREE = 0
FIXED = 1
DRIVEN = 2
