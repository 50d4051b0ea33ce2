"""Probabilistic slope stability: ensembles of realisations of a scene on Dask (issue 16).

A scene value given as a distribution (rockdem.ensembles.distributions) is sampled member by
member from one master seed (rockdem.ensembles.sampling); each member is a limit-equilibrium,
``fos`` or ``run`` job (rockdem.ensembles.jobs) on a Dask LocalCluster or a remote scheduler
(rockdem.ensembles.cluster); results are stored batch by batch as they finish
(rockdem.ensembles.members) and gathered into PoF, FS distribution, reliability index and
sensitivities (rockdem.ensembles.gather), with figures (rockdem.ensembles.figures).
docs/ensembles.md.
"""

__all__ = ["EnsembleError", "EnsembleResult", "ensemble"]


def __getattr__(name):
    # Lazy: the CLI imports rockdem.ensembles.command to build its parser, and `rockdem run`
    # should not pay for scipy.stats and the driver. (The package is "ensembles" so that
    # importing it never shadows the API function rockdem.ensemble.)
    if name == "EnsembleError":
        from rockdem.ensembles.distributions import EnsembleError

        return EnsembleError
    if name in ("EnsembleResult", "ensemble"):
        from rockdem.ensembles import driver

        return getattr(driver, name)
    raise AttributeError(f"module 'rockdem.ensembles' has no attribute {name!r}")
