"""Shi's discontinuous deformation analysis: the driver (:mod:`.driver`), its set-up
(:mod:`.setup`), the compiled step (:mod:`.step`), the block and contact terms of the system
(:mod:`.blocks`, :mod:`.contacts`, :mod:`.interactions`) and its linear algebra
(:mod:`.linalg`)."""
