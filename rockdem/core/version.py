"""rockdem's version (as in pyproject.toml): written into checkpoints, summaries and scene
fingerprints, read here by the layers below the top-level package."""

__version__ = "0.1.0"
