"""The scene: what a user declares, as validated dataclasses (:mod:`rockdem.scene.scene`), the
``[[stage]]`` tables (:mod:`rockdem.scene.stages`) and the TOML reader and writer
(:mod:`rockdem.scene.toml`)."""
