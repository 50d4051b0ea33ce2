"""Kawai's rigid-body–spring model: the static driver (:mod:`.driver`, with its outputs in
:mod:`.outputs` and the solver-free parts of its event-by-event path in :mod:`.path`), the bond
kernels (:mod:`.kernels`) and the bonded cells of the explicit solvers (:mod:`.cells`)."""
