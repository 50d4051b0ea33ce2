"""The joint-law call of the 3D contact loop: the shared laws on a two-component shear vector.

Every law of :mod:`rockdem.laws` runs in 3D through :func:`rockdem.laws.dispatch.update_traction`
with the shear increment ``dus = (du1, du2)`` in the contact's transported basis (t₁, t₂): the
laws read the number of components from the 2-tuple and keep component 1 in the 3D row's
extension columns (CH3_TS2, CH3_US2; :mod:`rockdem.laws.shear`). The settle's friction lock
(:mod:`.start`) wraps the call, out of line.
"""

from __future__ import annotations

from numba import njit

from rockdem.core.layout import CF_FAILED, CF_STATE, CH_LAW, CH_TS
from rockdem.core.layout3d import CH3_TS2
from rockdem.laws.coulomb import KS, STATE_SLIP, STATE_STICK
from rockdem.laws.dispatch import update_traction


@njit(cache=True)
def _locked_update(law_id, prm, chist, cflag, c, overlap, du1, du2, dt, area):
    """The law update with friction locked (the settle only, so out of line): a contact that
    would slip stays elastic, τ = τ_old + ks Δus, with its failed flag and the first four
    law-state columns put back (as 2D's ``_lock_save`` / ``_lock_restore``)."""
    t1, t2 = chist[c, CH_TS], chist[c, CH3_TS2]
    failed = cflag[c, CF_FAILED]
    s0, s1, s2, s3 = (
        chist[c, CH_LAW],
        chist[c, CH_LAW + 1],
        chist[c, CH_LAW + 2],
        chist[c, CH_LAW + 3],
    )
    d = update_traction(law_id, prm, chist, cflag, c, overlap, (du1, du2), dt, area)
    if cflag[c, CF_STATE] == STATE_SLIP:
        chist[c, CH_TS] = t1 + prm[KS] * du1
        chist[c, CH3_TS2] = t2 + prm[KS] * du2
        chist[c, CH_LAW] = s0
        chist[c, CH_LAW + 1] = s1
        chist[c, CH_LAW + 2] = s2
        chist[c, CH_LAW + 3] = s3
        cflag[c, CF_FAILED] = failed
        cflag[c, CF_STATE] = STATE_STICK
        d = 0.0
    return d


@njit(cache=True, inline="always")
def traction3(law_id, prm, chist, cflag, c, overlap, du1, du2, dt, area, locked):
    """Advance sub-contact ``c``'s tractions by one step; the dissipation (J/m²), NaN for an
    unknown law id (the step reports it).

    ``locked`` (the settle): friction locked, :func:`_locked_update` (measured: inlined, the
    lock's saves cost 50 of 150 ns per sub-contact, so the run's loop does not carry them).
    """
    if locked:
        return _locked_update(law_id, prm, chist, cflag, c, overlap, du1, du2, dt, area)
    return update_traction(law_id, prm, chist, cflag, c, overlap, (du1, du2), dt, area)
