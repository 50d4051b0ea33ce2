"""Joint laws: one file per law, a registry by name, one compiled dispatch for the contact loop.

Laws: ``coulomb``, ``bilinear-coulomb``, ``barton-bandis`` (alias ``barton-cundall``),
``continuously-yielding``, ``rate-state``. ``get_law(name)`` returns the
:class:`~rockdem.laws.base.JointLaw` description used by the scene reader (parameter schema)
and by the solvers (``law_id`` for the compiled switch in :mod:`rockdem.laws.dispatch`;
``provides`` for the capability check of :func:`rockdem.model.model.build_model`).
"""

from __future__ import annotations

from rockdem.core.errors import SceneError
from rockdem.laws.barton_bandis import BARTON_BANDIS
from rockdem.laws.base import PARAM_WIDTH, STATE_WIDTH, JointLaw, Param
from rockdem.laws.bilinear_coulomb import BILINEAR_COULOMB
from rockdem.laws.continuously_yielding import CONTINUOUSLY_YIELDING
from rockdem.laws.coulomb import COULOMB
from rockdem.laws.rate_state import RATE_STATE

#: All laws by canonical name (docs/joint-laws.md describes each).
LAWS: dict[str, JointLaw] = {
    law.name: law
    for law in (COULOMB, BILINEAR_COULOMB, BARTON_BANDIS, CONTINUOUSLY_YIELDING, RATE_STATE)
}
assert len({law.law_id for law in LAWS.values()}) == len(LAWS), "law ids must be unique"

_ALIASES = {alias: law for law in LAWS.values() for alias in (law.name, *law.aliases)}


def get_law(name: str, where: str | None = None) -> JointLaw:
    """Return the law registered as ``name`` (or an alias); SceneError listing the known ones."""
    law = _ALIASES.get(name) if isinstance(name, str) else None
    if law is None:
        raise SceneError(
            f"unknown joint law {name!r}; known laws: " + ", ".join(sorted(_ALIASES)), where
        )
    return law


__all__ = ["LAWS", "PARAM_WIDTH", "STATE_WIDTH", "JointLaw", "Param", "get_law"]
