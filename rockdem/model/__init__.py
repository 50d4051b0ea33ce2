"""The model: a validated :class:`~rockdem.scene.scene.Scene` turned into the arrays the solvers
step (:mod:`rockdem.model.model`), the size limits checked before a run
(:mod:`rockdem.model.limits`) and what loads it (:mod:`rockdem.model.loading`)."""
