"""Probabilistic slope stability: ensembles of realisations of a scene on Dask (issue 16).

A scene value given as a distribution (rockdem.ensemble.distributions) is sampled member by
member from one master seed (rockdem.ensemble.sampling); each member is a limit-equilibrium,
``fos`` or ``run`` job (rockdem.ensemble.jobs) on a Dask LocalCluster or a remote scheduler
(rockdem.ensemble.cluster); results are stored batch by batch as they finish
(rockdem.ensemble.members) and gathered into PoF, FS distribution, reliability index and
sensitivities (rockdem.ensemble.gather), with figures (rockdem.ensemble.figures).
docs/ensembles.md.
"""

import sys
import types

__all__ = ["EnsembleError", "EnsembleResult", "ensemble"]


class _CallablePackage(types.ModuleType):
    """``rockdem.ensemble(...)`` stays the API function after this package is imported: the
    import system sets the attribute ``rockdem.ensemble`` to the package, which would
    otherwise shadow the function of rockdem/__init__.py."""

    def __call__(self, scene, samples=None, *, out, **kw):
        from rockdem.ensemble.driver import ensemble

        return ensemble(scene, samples, out=out, **kw)


sys.modules[__name__].__class__ = _CallablePackage


def __getattr__(name):
    # Lazy: the CLI imports rockdem.ensemble.command to build its parser, and `rockdem run`
    # should not pay for scipy.stats and the driver.
    if name == "EnsembleError":
        from rockdem.ensemble.distributions import EnsembleError

        return EnsembleError
    if name in ("EnsembleResult", "ensemble"):
        from rockdem.ensemble import driver

        return getattr(driver, name)
    raise AttributeError(f"module 'rockdem.ensemble' has no attribute {name!r}")
