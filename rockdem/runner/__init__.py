"""Running a scene: the event loop and its outputs (:mod:`rockdem.runner.runner`), staged
analysis (:mod:`rockdem.runner.stages`) and the result object (:mod:`rockdem.runner.results`)."""
