"""Explicit distinct-element method (UDEC lineage): the driver (:mod:`.driver`), its compiled
step (:mod:`.kernels`) and the settled start (:mod:`.start`)."""
