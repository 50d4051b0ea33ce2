"""Running a scene: set-up and take-down of one run (:mod:`rockdem.runner.runner`), its event loop
(:mod:`rockdem.runner.loop`), one writer per output (:mod:`rockdem.runner.writers`), the summary
(:mod:`rockdem.runner.summary`), staged analysis (:mod:`rockdem.runner.stages`, with the stage
model in :mod:`rockdem.runner.stage_model` and the stage solver in
:mod:`rockdem.runner.staged_solver`) and the result object (:mod:`rockdem.runner.results`)."""
