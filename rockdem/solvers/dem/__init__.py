"""Explicit distinct-element method (UDEC lineage): the driver (:mod:`.driver`, its reports in
:mod:`.report`), the compiled step (:mod:`.step`: the chunk of steps; :mod:`.forces`: contact
forces; :mod:`.integrate`: the block update; :mod:`.state`: the state layout and the kernels'
argument tuples; :mod:`.kernels`: all of them as one namespace) and the settled start
(:mod:`.start`)."""
