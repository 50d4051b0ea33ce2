"""How far to trust a run: a verdict from the accuracy ledger of its summary.

Every run's ``summary.json`` carries an accuracy ledger (energy balance, overlaps, Δt against its
bound, DDA's open–close statistics). :func:`assess` reads it and returns one verdict with the
reasons, so that a user sees at a glance whether a result needs a second look:

``"good"``
    every indicator is within the range where the validation suite (V1–V3, tradeoff study)
    meets its tolerances;
``"check"``
    an indicator is outside that range, but not by enough to make the result wrong by itself
    (e.g. an energy residual of a few per mille after impacts);
``"poor"``
    an indicator says the numbers are unlikely to be accurate (e.g. overlaps of several per cent
    of the block size, energy created by the scheme, an unstable run).

Thresholds (dimensionless) and why:

=========================== ========== ========= ==================================================
indicator                   good ≤     check ≤   reason
=========================== ========== ========= ==================================================
energy relative residual    1e-3       1e-2      smooth sliding closes to 1e-8; an impact costs
                                                 O(Δt²) of the energy exchanged (0.24 % for a
                                                 bouncing block at dt_safety 0.5)
max overlap / block size    1e-3       1e-2      the joint stiffness stands in for a rigid
                                                 contact; at 1 % of the block the geometry of the
                                                 contact itself has changed
max overlap / contact len.  1e-2       1e-1      overlap comparable with the contact length turns
                                                 a face contact into a corner contact
Δt / Δt_crit (DEM)          1          1         above the bound the explicit scheme may diverge
=========================== ========== ========= ==================================================

DDA adds: penalty raised during the run (check: the penetration limit was reached), friction
states left pending at the iteration cap (check); a step that does not converge after all its
time-step cuts stops the run as unstable (poor). Static RBSM: load steps left without a
converged equilibrium (poor). A quasi-static run that ended without reaching its
unbalanced-force ratio is "check". An indicator the solver does not measure is not graded and
is listed under ``not_measured``. A model that nothing loads (the summary's ``loads`` is empty,
see :mod:`rockdem.loading`, and it starts without kinetic or spring energy) is "check" with a
note saying so: its energy ledger is round-off (~1e-20 J/m), so its residual is not graded.
"""

from __future__ import annotations

import math

#: (good ≤, check ≤) per indicator.
RESIDUAL = (1e-3, 1e-2)
OVERLAP_SIZE = (1e-3, 1e-2)
OVERLAP_LENGTH = (1e-2, 1e-1)

_RANK = {"good": 0, "check": 1, "poor": 2}


def _grade(value: float, limits: tuple[float, float]) -> str:
    if not math.isfinite(value):
        return "poor"
    if value <= limits[0]:
        return "good"
    return "check" if value <= limits[1] else "poor"


def assess(summary: dict) -> dict:
    """Verdict and reasons for a run's summary.

    Parameters
    ----------
    summary : dict
        The run summary (``Result.summary`` / ``summary.json``) before the accuracy entry.

    Returns
    -------
    dict
        ``{"verdict": "good" | "check" | "poor", "notes": [str, ...], "not_measured":
        [str, ...]}``: a note per indicator that is not "good", naming the value, its threshold
        and what to change; the indicators this solver does not report.
    """
    verdict = "good"
    notes: list[str] = []

    def worse(grade: str, note: str) -> None:
        nonlocal verdict
        if grade == "good":
            return
        notes.append(f"{grade}: {note}")
        if _RANK[grade] > _RANK[verdict]:
            verdict = grade

    if summary.get("status") == "unstable":
        worse("poor", f"the run became unstable ({summary.get('message', '')})")
    # An indicator a solver does not measure is not graded (the static RBSM solver has no
    # energy ledger and no contact overlaps); it is listed under "not_measured".
    missing = []
    energy = summary.get("energy") or {}
    # Nothing loads the model (rockdem.loading): it stays at rest and its ledger is round-off,
    # so a residual relative to it says nothing about the time step; say what is wrong instead.
    unloaded = (
        summary.get("loads") == []
        and not float(energy.get("initial_elastic", 0.0))
        and not float(energy.get("initial_kinetic", 0.0))
    )
    if unloaded:
        worse(
            "check",
            "nothing loads the model (no gravity, initial velocity, prescribed motion, water, "
            "bolt pretension or [[load]]): the blocks stay where they are, so the run shows "
            "nothing and its energy balance is not graded; add [scene] gravity or a load",
        )
    elif "relative_residual" in energy:
        residual = abs(float(energy["relative_residual"]))
        worse(
            _grade(residual, RESIDUAL),
            f"energy balance residual {residual:.3g} of the largest energy term (good <= "
            f"{RESIDUAL[0]:g}): reduce the time step (dt_safety, or DDA dt) if it is not due to "
            "a few impacts",
        )
    else:
        missing.append("energy balance")
    if "max_overlap_to_size" in summary:
        ovl = float(summary["max_overlap_to_size"])
        worse(
            _grade(ovl, OVERLAP_SIZE),
            f"largest overlap {ovl:.3g} of the block size (good <= {OVERLAP_SIZE[0]:g}): raise "
            "the joint stiffness (kn, or the DDA penalty)",
        )
    else:
        missing.append("overlap / block size")
    if "max_overlap_to_length" in summary:
        ovl_len = float(summary["max_overlap_to_length"])
        worse(
            _grade(ovl_len, OVERLAP_LENGTH),
            f"largest overlap {ovl_len:.3g} of its contact length (good <= "
            f"{OVERLAP_LENGTH[0]:g}): raise the joint stiffness",
        )
    else:
        missing.append("overlap / contact length")
    if summary.get("solver") == "dem":
        ratio = float(summary.get("dt_ratio", 0.0))
        if ratio > 1.0:
            worse("poor", f"dt is {ratio:.3g} x the stability bound dt_crit")
    if summary.get("solver") == "rbsm":
        unconverged = int(summary.get("unconverged_equilibria", 0))
        if unconverged:
            worse(
                "poor",
                f"{unconverged} load step(s) ended without a converged equilibrium after bond "
                "breaking",
            )
    if summary.get("solver") == "dda":
        # (A step that does not converge after all its time-step cuts stops the run as
        # unstable, which is graded above.)
        raises = int(summary.get("penalty_raises", 0))
        if raises:
            worse(
                "check",
                f"the penalty was raised {raises} time(s) to reach the penetration limit "
                f"(now {summary.get('penalty_factor', math.nan):.3g} x E): start with a higher "
                "penalty",
            )
        capped = int(summary.get("oci_capped_friction_steps", 0))
        if capped:
            worse(
                "check",
                f"{capped} step(s) accepted with friction states still changing at the "
                "open-close iteration cap",
            )
    if summary.get("mode") == "quasi-static" and summary.get("status") == "completed":
        worse(
            "check",
            f"quasi-static run ended at the duration without reaching equilibrium (unbalanced "
            f"ratio {float(summary.get('unbalanced_ratio', math.nan)):.3g})",
        )
    return {"verdict": verdict, "notes": notes, "not_measured": missing}
