"""Member jobs: one realisation's scene dictionary → its factor of safety or runout.

Three kinds, chosen by the ensemble's ``method``:

``le``   the limit-equilibrium references of :mod:`rockdem.analysis`, parameters from the
         ``[ensemble.le]`` table (microseconds to milliseconds a member):
         ``analysis = "planar"``  :func:`rockdem.analysis.planar.plane_failure` keywords;
         ``analysis = "wedge"``   plane1, plane2, face, top ([dip, dip direction]), height,
                                  unit_weight, friction1, friction2, cohesion1, cohesion2, water
                                  (:func:`rockdem.analysis.wedge.wedge_factor_of_safety`);
         ``analysis = "toppling"`` heights, width, base_angle, step, unit_weight, toe_height (a
                                  :class:`~rockdem.analysis.stepped_base.ToppleGeometry`; or
                                  ``example = true`` for Goodman–Bray's), friction_angle,
                                  side_friction_angle; FS = tan φ / tan φ_crit with φ_crit from
                                  :func:`~rockdem.analysis.toppling.critical_friction_angle`
                                  (Wyllie & Mah's definition on the friction coefficient).
         A string value is a key path into the member's scene (``"joint.plane.friction"``), so
         the LE and the DEM members see the same sampled inputs.
``fos``  :func:`rockdem.factor_of_safety` of the member's scene (strength reduction, seconds to
         minutes a member).
``run``  :func:`rockdem.run` of the member's scene; the runout is the largest centroid
         displacement of any block at the end (m), a failure when it exceeds ``runout_limit``.

A member that raises a :class:`~rockdem.core.errors.RockdemError` (a sampled value the scene
refuses, an unstable run) is recorded with status ``"error"`` and the message as its reason;
any other exception too (with its type), so that no member is ever dropped.
"""

from __future__ import annotations

import copy
import math
import os
import time

import numpy as np

from rockdem.core.errors import RockdemError
from rockdem.ensembles.distributions import EnsembleError
from rockdem.ensembles.sampling import get_path, set_path

__all__ = ["METHODS", "run_members"]

METHODS = ("le", "fos", "run")
_LE = ("planar", "wedge", "toppling")


def _resolve(value, values: dict, template: dict):
    """Key-path strings of an ``[ensemble.le]`` value replaced by the member's values (its
    sampled ``values`` by path, else the fixed value of the scene ``template``)."""
    if isinstance(value, str):
        return values[value] if value in values else get_path(template, value)
    if isinstance(value, list):
        return [_resolve(v, values, template) for v in value]
    return value


def le_factor(le: dict, values: dict, template: dict) -> tuple[float, str]:
    """(FS, note) of one member by limit equilibrium (module docstring) from its sampled
    ``values`` ({key path: value}) and the scene ``template``; note is "" or says why the
    formula is outside its validity."""
    from rockdem.analysis import planar, stepped_base, toppling, wedge

    # An [ensemble.le] value that is itself a distribution (or a ref) was sampled under its own
    # path, ensemble.le.<key>[.<index>]: put it in a copy of the (small) table.
    holder = {"ensemble": {"le": copy.deepcopy(le)}}
    for path, v in values.items():
        if path.startswith("ensemble.le."):
            set_path(holder, path, v)
    le = holder["ensemble"]["le"]
    kw = {k: _resolve(v, values, template) for k, v in le.items() if k != "analysis"}
    kind = le.get("analysis")
    if kind == "planar":
        r = planar.plane_failure(**kw)
        return r.fs, "lift-off: N' < 0, formula outside its validity" if r.lift_off else ""
    if kind == "wedge":
        g = wedge.wedge_geometry(
            *(kw.pop(k) for k in ("plane1", "plane2", "face", "top", "height"))
        )
        r = wedge.wedge_factor_of_safety(g, **kw)
        return r.fs, "" if r.mode == "both planes" else r.mode
    if kind == "toppling":
        phi = kw.pop("friction_angle")
        side = kw.pop("side_friction_angle", None)
        if kw.pop("example", False):
            g = stepped_base.goodman_bray_example(**kw)
        else:
            kw["heights"] = tuple(kw["heights"])
            g = stepped_base.ToppleGeometry(**kw)
        crit = toppling.critical_friction_angle(g, side).friction_angle
        return math.tan(math.radians(phi)) / math.tan(math.radians(crit)), ""
    raise EnsembleError(f"[ensemble.le] analysis = {kind!r}; expected one of {', '.join(_LE)}")


def _scene(data: dict, source):
    from rockdem.scene import scene_from_dict

    plain = {k: v for k, v in data.items() if k != "ensemble"}
    return scene_from_dict(plain, source)


def _one(spec: dict, sampler, row) -> dict:
    """The result fields of one member (may raise)."""
    method = spec["method"]
    if method == "le":
        fs, note = le_factor(spec["le"], sampler.member_values(row), sampler.template)
        return {"fs": fs, "runout": None, "reason": note}
    scene = _scene(sampler.member_scene(row), spec.get("source"))
    if method == "fos":
        from rockdem.fos import factor_of_safety

        r = factor_of_safety(scene, joints=spec.get("joints"), tolerance=spec.get("tolerance"))
        if r.factor is not None:
            return {"fs": r.factor, "runout": None, "reason": ""}
        lo, hi = r.bracket
        # No bracket: stable up to lo (fs > lo) or unstable down to hi (fs < hi). The bound is
        # recorded as the FS, so PoF (FS < 1) stays right whenever the bound is on one side of 1.
        return {"fs": lo if hi is None else hi, "runout": None, "reason": r.headline()}
    from rockdem.runner.runner import run

    res = run(scene, out=None, progress=False)
    h = res.history
    runout = max(float(h.displacement(n)[-1]) for n in h.names) if h.names else 0.0
    reason = res.summary.get("message", "") if res.summary["status"] == "unstable" else ""
    return {"fs": None, "runout": runout, "reason": reason}


def run_members(sampler, spec: dict, members, rows) -> list[dict]:
    """Run a batch of members (on a Dask worker); one result dict per member.

    Parameters
    ----------
    sampler : rockdem.ensembles.sampling.Sampler
    spec : dict
        ``method``, ``le`` (table), ``joints``, ``tolerance``, ``runout_limit``, ``source``.
    members : (m,) int
        Member indices.
    rows : (m, n_inputs) float64
        Their input values (:meth:`Sampler.sample`).

    Returns
    -------
    list of dict
        member, status (``"ok"`` or ``"error"``), fs, runout, failed (FS < 1, or runout >
        runout_limit for ``run``; None when undefined), reason, and (batch files only, not
        members.csv) wall_s, cpu_s and the worker's pid.
    """
    out = []
    limit = spec.get("runout_limit")
    for k, row in zip(members, np.asarray(rows, dtype=np.float64), strict=True):
        t0, c0 = time.perf_counter(), time.process_time()
        rec = {"member": int(k), "status": "ok", "fs": None, "runout": None, "reason": ""}
        try:
            rec.update(_one(spec, sampler, row))
        except RockdemError as err:
            rec.update(status="error", reason=f"{type(err).__name__}: {err}")
        except Exception as err:  # noqa: BLE001 — a member must never be dropped silently
            rec.update(status="error", reason=f"unexpected {type(err).__name__}: {err}")
        fs = rec["fs"] = None if rec["fs"] is None else float(rec["fs"])
        runout = rec["runout"] = None if rec["runout"] is None else float(rec["runout"])
        if rec["status"] != "ok":
            rec["failed"] = None
        elif fs is not None:
            rec["failed"] = bool(fs < 1.0)
        else:
            rec["failed"] = None if limit is None or runout is None else bool(runout > limit)
        rec["wall_s"] = time.perf_counter() - t0
        rec["cpu_s"] = time.process_time() - c0
        rec["pid"] = os.getpid()  # which worker (batch files only, not members.csv)
        out.append(rec)
    return out
