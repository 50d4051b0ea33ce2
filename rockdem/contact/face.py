"""Consistent face contacts: two end contacts of one edge-to-edge contact share a spring bed.

Two flat faces in contact (an edge of piece A along an edge of piece B) appear in the narrow
phase as two corner contacts, one at each end of the overlap (``narrowphase2d``). Lumped, each
end is a spring kn L_i δ_i at its own corner: a trapezoid rule of the face's spring bed, whose
rocking stiffness is three times that of the bed (kn D³/4 instead of kn D³/12 for a face of
length D). A squat block sliding on such a face rocks, lifts its rear end and chatters
(docs/architecture.md, "Face contacts").

For rigid blocks the overlap along a face is exactly linear between the two end overlaps δ1,
δ2, so the spring bed's energy and its consistent nodal forces are known in closed form. With
w_i the normal displacement of end i (overlap + the joint's dilation), L_i its contact length
and L̄ = (L1 + L2)/2 (≈ D/2), per unit kn:

* both ends compressed (or a joint with tensile strength, whose bed is linear on both sides):

      U = ½ [L1 w1² + L2 w2² − (L̄/3)(w1 − w2)²]          (= ½ ∫ w² ds when L1 = L2 = D/2)
      F1 = L1 w1 − (L̄/3)(w1 − w2),  F2 = L2 w2 + (L̄/3)(w1 − w2)

  (the lumped springs plus a transfer (L̄/3)(w1 − w2) from the more to the less compressed end:
  the same total force, the bed's rocking stiffness);
* one end open, no tension (w1 > 0 ≥ w2): the bed is compressed over a = 2L̄ ρ from end 1,
  ρ = w1 / (w1 − w2):

      U_bed = 2L̄ w1³ / (6 (w1 − w2)) + ¼ (L1 − L2) w1²

  which matches the compressed form with C¹ continuity at w2 = 0 and tends to 0 as the face
  lifts. A lifted face must become the lumped corner of the narrow phase, ½ L1 w1², before its
  open end leaves the detection band, so over w2 ∈ [0, −h] (h = ``blend``) the energy blends
  smoothly, U = (1 − s) U_bed + s ½ L1 w1², s = 3x² − 2x³, x = −w2 / h. No energy function can
  join the two without a tensile force at the open end (the corner is stiffer than the lifted
  bed); here it is ½ L1 w1² s′, of order kn L δ1² / h — ~1e-5 of the contact force for δ1 of
  µm and h of cm.

Forces are the exact gradient of U, so normal contact stays exactly conservative and the energy
ledger books U (``face_energy``). The law of each end is then evaluated at the *effective*
normal displacement F_i / L_i (its normal stress is kn F_i / L_i), which also gives each end the
friction capacity of its share of the bed. Only laws with a linear normal spring use this
(Coulomb, bilinear Coulomb, rate-state); Barton–Bandis and continuously yielding keep lumped
ends.
"""

from __future__ import annotations

from numba import njit


@njit(cache=True, inline="always")
def _smooth(w2, blend):
    """(s, ds/dw2) of the blend from the bed (s = 0 at w2 = 0) to the corner (s = 1 at −h)."""
    x = -w2 / blend
    if x >= 1.0:
        return 1.0, 0.0
    return x * x * (3.0 - 2.0 * x), -6.0 * x * (1.0 - x) / blend


@njit(cache=True, inline="always")
def _one_open(w1, w2, l1, l2, blend):
    """(F1, F2, U) per kn of a face compressed at end 1 only (w1 > 0 ≥ w2)."""
    lbar = 0.5 * (l1 + l2)
    span = w1 - w2
    bed = 2.0 * lbar * w1 * w1 * w1 / (6.0 * span) + 0.25 * (l1 - l2) * w1 * w1
    f1_bed = (
        2.0 * lbar * w1 * w1 * (2.0 * w1 - 3.0 * w2) / (6.0 * span * span) + 0.5 * (l1 - l2) * w1
    )
    f2_bed = 2.0 * lbar * w1 * w1 * w1 / (6.0 * span * span)
    corner = 0.5 * l1 * w1 * w1
    s, ds = _smooth(w2, blend)
    u = (1.0 - s) * bed + s * corner
    f1 = (1.0 - s) * f1_bed + s * l1 * w1
    f2 = (1.0 - s) * f2_bed + (corner - bed) * ds
    return f1, f2, u


@njit(cache=True, inline="always")
def face_forces(w1, w2, l1, l2, tension, blend):
    """Consistent nodal forces and energy of a face's spring bed, per unit kn.

    Parameters
    ----------
    w1, w2 : float
        Normal displacement (m) of the two end contacts: overlap + dilation.
    l1, l2 : float
        Their contact lengths (m).
    tension : bool
        The joint carries tension: the bed is linear on both sides of w = 0.
    blend : float
        Width h (m) over which a lifted face turns into a lumped corner (module doc).

    Returns
    -------
    w1e, w2e : float
        Effective normal displacements F_i / L_i (m): the joint law of end i evaluated there
        gives the end its consistent nodal force.
    u : float
        Energy of the bed per unit kn (m³; × kn: J per m thickness).
    """
    if tension or (w1 >= 0.0 and w2 >= 0.0):
        t = (0.5 * (l1 + l2) / 3.0) * (w1 - w2)
        u = 0.5 * (l1 * w1 * w1 + l2 * w2 * w2 - t * (w1 - w2))
        return w1 - t / l1, w2 + t / l2, u
    if w1 <= 0.0 and w2 <= 0.0:
        return w1, w2, 0.0
    if w1 > 0.0:
        f1, f2, u = _one_open(w1, w2, l1, l2, blend)
        return f1 / l1, f2 / l2, u
    f2, f1, u = _one_open(w2, w1, l2, l1, blend)
    return f1 / l1, f2 / l2, u
