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

Chatter (DEM; ``summary["chatter"]``, rockdem.solvers.dem.driver.DemSolver.chatter). The ledger
closes for a block that rocks and bounces on stiff corner springs — it is all real work within the
model — so three rates of the run are graded too:

=========================== ========== ========= ==================================================
indicator                   good ≤     check ≤   reason
=========================== ========== ========= ==================================================
flight share of a block     0.01       0.1       share of the steps a block that touched at t = 0
                                                 spent with no closed contact, counted only for
                                                 short flights (≥ 10 flights of ≤ 200 steps on
                                                 average): bouncing at the contact frequency
contact opening rate        1e-4       1e-3      openings per contact closed at t = 0 per step:
                                                 a contact that opens and closes every few tens
                                                 of steps rings at its own frequency
friction deficit 1 − ratio  0.02       0.1       1 − Σ|τ|L / Σ τ_max L over sliding Coulomb
                                                 contact-steps (≥ 100): a sliding contact that
                                                 sticks or lifts part of the time transmits less
                                                 friction than its capacity
=========================== ========== ========= ==================================================

A DEM run whose blocks touched at t = 0 under gravity and that was started ``as-placed`` is
"check": its result contains the sudden-load transient (for the T3 block +1.6 % runout at 1 s).

The fixed runs (blocks started at equilibrium on consistent face contacts) have no flights, no
openings and a ratio of 1 to round-off; the undamped as-placed T3 block (2 × 2 m on 35°,
φ = 30°) is "check" (started as placed) — on consistent face contacts it no longer chatters —
and the as-placed V1 stick row (2 × 1 m on 30°, φ = 35°) is "poor" (in flight 74 % of its steps,
contacts opening every ~150 steps; docs/architecture.md, "Blocks at rest").

DDA adds: penalty raised during the run (check: the penetration limit was reached), friction
states left pending at the iteration cap (check); a step that does not converge after all its
time-step cuts stops the run as unstable (poor). Static RBSM: load steps left without a
converged equilibrium (poor). A quasi-static run that ended without reaching its
unbalanced-force ratio is "check". An indicator the solver does not measure is not graded and
is listed under ``not_measured``. A model that nothing loads (the summary's ``loads`` is empty,
see :mod:`rockdem.model.loading`, and it starts without kinetic or spring energy) is "check" with a
note saying so: its energy ledger is round-off (~1e-20 J/m), so its residual is not graded.
"""

from __future__ import annotations

import math

from rockdem.core.methods import METHODS

#: (good ≤, check ≤) per indicator.
RESIDUAL = (1e-3, 1e-2)
FLIGHT_SHARE = (1e-2, 1e-1)
OPENING_RATE = (1e-4, 1e-3)
FRICTION_DEFICIT = (2e-2, 1e-1)
#: A tracked block's flights count as chatter from this many flights ...
CHATTER_MIN_FLIGHTS = 10
#: ... of at most this many steps on average.
CHATTER_FLIGHT_STEPS = 200
#: Sliding contact-steps needed before the friction ratio is graded.
CHATTER_MIN_SLIDING = 100
OVERLAP_SIZE = (1e-3, 1e-2)
OVERLAP_LENGTH = (1e-2, 1e-1)

_RANK = {"good": 0, "check": 1, "poor": 2}


def _grade(value: float, limits: tuple[float, float]) -> str:
    if not math.isfinite(value):
        return "poor"
    if value <= limits[0]:
        return "good"
    return "check" if value <= limits[1] else "poor"


def _grade_chatter(ch: dict, worse) -> None:
    """Grade the chatter statistics of a DEM run (module doc)."""
    share = float(ch.get("flight_share", 0.0))
    worse(
        _grade(share, FLIGHT_SHARE),
        f"block '{ch.get('flight_block')}' was in flight {100 * share:.3g} % of the steps in "
        f"{ch.get('flights')} short flights (good <= {100 * FLIGHT_SHARE[0]:g} %): it bounces "
        "on its contacts; start from equilibrium ([solver] start) or add normal contact "
        "damping",
    )
    rate = float(ch.get("opening_rate", 0.0))
    worse(
        _grade(rate, OPENING_RATE),
        f"contacts opened {rate:.3g} times per contact per step (good <= {OPENING_RATE[0]:g}): "
        "they open and close at the contact frequency",
    )
    ratio = ch.get("sliding_friction_ratio")
    if ratio is not None:
        deficit = 1.0 - float(ratio)
        worse(
            _grade(deficit, FRICTION_DEFICIT),
            f"sliding contacts transmitted {100 * float(ratio):.3g} % of their friction "
            f"capacity (good >= {100 * (1 - FRICTION_DEFICIT[0]):g} %): they stick or lift "
            "part of the time while their blocks slide (rocking)",
        )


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
    # Nothing loads the model (rockdem.model.loading): it stays at rest and its ledger is round-off,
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
    method = METHODS.get(summary.get("solver"))
    if method is not None and method.explicit:
        ratio = float(summary.get("dt_ratio", 0.0))
        if ratio > 1.0:
            worse("poor", f"dt is {ratio:.3g} x the stability bound dt_crit")
    chatter = summary.get("chatter")
    if chatter:
        _grade_chatter(chatter, worse)
    grader = _METHOD_GRADERS.get(method.name) if method is not None else None
    if grader is not None:
        grader(summary, worse)
    if summary.get("mode") == "quasi-static" and summary.get("status") == "completed":
        worse(
            "check",
            f"quasi-static run ended at the duration without reaching equilibrium (unbalanced "
            f"ratio {float(summary.get('unbalanced_ratio', math.nan)):.3g})",
        )
    return {"verdict": verdict, "notes": notes, "not_measured": missing}


def _grade_start(summary: dict, worse) -> None:
    """DEM: blocks touching at t = 0 started as placed (the release transient is in the run)."""
    chatter = summary.get("chatter")
    start = summary.get("start") or {}
    gravity = (summary.get("settings") or {}).get("gravity")
    if (
        start.get("start") == "as-placed"
        and start.get("requested") == "as-placed"
        and int((chatter or {}).get("tracked_blocks", 0)) > 0
        and gravity is not None
    ):
        worse(
            "check",
            f"{chatter['tracked_blocks']} block(s) touching at t = 0 started as placed "
            '([solver] start = "as-placed"): their contacts took the load suddenly, from zero '
            "force, and the release transient is part of the result (what an impact test "
            'wants; for blocks at rest use start = "equilibrium")',
        )


def _grade_rbsm(summary: dict, worse) -> None:
    """Static RBSM: load steps whose equilibrium did not converge after bond breaking."""
    unconverged = int(summary.get("unconverged_equilibria", 0))
    if unconverged:
        worse(
            "poor",
            f"{unconverged} load step(s) ended without a converged equilibrium after bond breaking",
        )


def _grade_dda(summary: dict, worse) -> None:
    """DDA: penalty raises and steps accepted at the open–close iteration cap. (A step that
    does not converge after all its time-step cuts stops the run as unstable, which is graded
    with the status.)"""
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


#: The indicators only one method's ledger reports, graded by that method's grader (by
#: ``[solver] method``; every other indicator is graded for whichever solver reports it).
_METHOD_GRADERS = {"dem": _grade_start, "rbsm": _grade_rbsm, "dda": _grade_dda}
