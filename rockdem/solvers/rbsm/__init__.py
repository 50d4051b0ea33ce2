"""Kawai's rigid-body–spring model: the static driver (:mod:`.driver`), the bond kernels
(:mod:`.kernels`) and the bonded cells of the explicit solvers (:mod:`.cells`)."""
