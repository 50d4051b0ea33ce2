"""DDA settings and arrays: what the Python driver builds once from a
:class:`~rockdem.model.model.Model`.

Defaults and their reasons (docs/scene-format.md, "DDA"):

* penalty of a contact p = ``penalty`` × the larger Young's modulus of its two blocks (a rigid
  fixed block without one takes the other's), per contact point (N/m per m thickness, Shi's
  convention: one spring per corner contact, not per unit length). Default 50: contact
  compliance 2 % of a block's. Per contact, not one model-wide value, so that a soft or small
  block's contact force is not lost in the round-off of a stiff penalty.
  Refused at ≥ 1e10 × E (scene validation); warned at ≤ 1 × E. Raised × 10 automatically
  (up to 1e8 × E) when a penetration exceeds ``max_penetration`` × the smaller block size.
* shear spring k_s = ``shear_ratio`` × p (default 0.4 = 1/h2 with Shi's h2 = 2.5).
* fixed points (``fixed_blocks = "points"``): p_f = 100 p at every outline vertex.
* time step: ``dt`` is the largest step; default duration / 100 (at most 0.01 s); cut to keep the
  largest vertex displacement of a step ≤ g2 × the block radius (default g2 = 0.05) and after
  open–close failures (× 0.3), grown back by ≤ 1.5 per step.
* open–close tolerance per contact: OCI_FORCE_BAND / penalty × the smaller block size (a force
  band of OCI_FORCE_BAND × E × size, independent of the penalty) plus a round-off floor.
* contact detection tolerance: at least twice the largest per-step displacement any block may
  make (2 g2 R_max), so a contact cannot be crossed unseen within a step.
"""

from __future__ import annotations

import math
import warnings

import numpy as np

from rockdem.core.errors import SceneError
from rockdem.geometry.blocks import DRIVEN, FIXED, FREE
from rockdem.interactions.bolts import BP_T0, N_BP
from rockdem.laws.coulomb import LAW_ID as COULOMB_ID
from rockdem.laws.coulomb import TAN_PSI
from rockdem.solvers.dda import blocks as B
from rockdem.solvers.dda import interactions as W
from rockdem.solvers.dda import state as S

#: Open–close force band per unit E and block size (tolerance = band × E / p × size).
OCI_FORCE_BAND = 5e-8
#: Largest automatic penalty, × E.
PENALTY_RAISE_MAX = 1e8
#: Fixed-point penalty / contact penalty.
FIXED_POINT_FACTOR = 100.0
#: Δt cut after an open–close failure, and the most cuts of one step.
DT_CUT = 0.3
MAX_CUTS = 12
#: Sliding contacts' normal forces (and closed springs' model gaps) must settle to this relative
#: change between iterations (0.1 %: the friction force of a block sliding at φ ≈ θ is the
#: small difference of two large forces, a looser band shows as a ~0.5 % error in its slip).
FN_TOLERANCE = 1e-3
#: A sliding contact whose plastic slip runs against its friction force by more than this many
#: open–close tolerances creates energy F_f |slip| (issue 22); a solve in which such contacts
#: create more than REVERSED_WORK_FRACTION of the friction work (created + dissipated by the
#: sliding contacts) is refused (Δt cut). Measured on the undamped jointed slope (DDA, 1 s):
#: refusing every reversal costs 4 × the steps; see docs/architecture.md.
REVERSED_SLIP_TOL = 10.0
REVERSED_WORK_FRACTION = 1e-2
#: Default largest step (s) when the scene gives no dt.
DEFAULT_DT_MAX = 0.01
#: Runaway overlap: a contact penetration beyond this fraction of the smaller block's size √area
#: (at the start, or with the penalty at its cap) stops the run as unstable (DEM's limit too).
OVERLAP_LIMIT = 0.5
#: Runaway kinetic energy: a step whose kinetic energy exceeds this multiple of the energy
#: available (DEM's factor), plus a floor ½ Σ m (KE_FLOOR_SPEED × size / dt)².
KE_FACTOR = 10.0
KE_FLOOR_SPEED = 1e-9
#: Largest skyline (direct solver) in bytes before the run stops and suggests "cg".
MAX_PROFILE_BYTES = 2e9
#: Factor on the strain stiffness of bonded cells: the assembly's compliance is the bonds' to
#: about 1/BONDED_CELL_STIFFENING (docs/rbsm.md, "what each solver does with bonds"). Measured
#: on the rock-bridge case: 10 … 300 run through the cracking; 1e3 blows up once the debris
#: cells (near-rigid, stiff undamped strain modes) hit the penalty contacts.
BONDED_CELL_STIFFENING = 300.0


def where_of(model) -> str:
    src = model.scene.source
    return f"{src}: " if src else ""


def resolve(model) -> dict:
    """Check the scene for DDA and return the settings (SI units). Raises SceneError."""
    scene = model.scene
    s = scene.solver
    b = model.blocks
    src = where_of(model)
    notes = []
    unknown = (b.kind == FREE) | ((b.kind == FIXED) & (s.fixed_blocks == "points"))
    mats = {m.name: m for m in scene.materials}
    used = sorted({int(m) for m in b.material[unknown]})
    for k in used:
        m = mats[model.material_names[k]]
        missing = [key for key in ("young", "poisson") if getattr(m, key) is None]
        if missing:
            raise SceneError(
                f"method = \"dda\" needs 'young' (Pa) and 'poisson' on the material of every "
                f"deformable block; missing {', '.join(repr(x) for x in missing)}",
                f"{src}[[material]] '{m.name}'",
            )
    young = [mats[model.material_names[k]].young for k in used]
    e_max = max(young) if young else 1.0
    # Each block's modulus; rigid fixed blocks without one are 0 (a contact takes the larger).
    block_young = np.array(
        [mats[model.material_names[k]].young or 0.0 for k in b.material], dtype=float
    )
    # Laws DDA cannot use were refused by build_model (JointLaw.refused_by / provides); the
    # others enter through their tangent stiffness and traction update (dda/contact_states.py).
    for j, law in enumerate(model.joint_law):
        if law == COULOMB_ID and model.params[j, TAN_PSI] > 0.0:
            notes.append(
                f"joint '{model.joint_names[j]}': dilation is not modelled by DDA (ignored)"
            )
    _check_bolts(model, unknown, src)
    if s.local_damping > 0.0:
        notes.append("[solver] damping (Cundall local damping) is not used by DDA; use k01 < 1")
    if s.penalty <= 1.0:
        notes.append(
            f"penalty = {s.penalty:g} × E is not stiffer than the blocks: contacts will "
            "penetrate about as much as the blocks deform and the shear springs let blocks slip "
            "before sliding starts (use 10 … 1e4); penetration beyond max_penetration raises it"
        )
    elif s.penalty > 1e6:
        notes.append(
            f"penalty = {s.penalty:g} × E is stiff: the system keeps about "
            f"{16 - math.log10(s.penalty):.0f} significant digits (10 … 1e4 works well)"
        )
    k01 = s.k01 if s.k01 is not None else (0.0 if s.mode == "quasi-static" else 1.0)
    dt_max = s.dt if s.dt is not None else min(DEFAULT_DT_MAX, s.duration / 100.0)
    penalty = s.penalty * e_max
    for n in notes:
        warnings.warn(n, stacklevel=3)
    return {
        "unknown": unknown,
        "e_max": e_max,
        "young": block_young,
        "penalty": penalty,
        "k01": k01,
        "dt_max": dt_max,
        "notes": notes,
    }


def _check_bolts(model, unknown, src) -> None:
    """DDA bolts may not end in a driven block (its motion's work through the bolt would not be
    booked): refused with the bolt named."""
    bolts = model.bolts
    if bolts is None:
        return
    b = model.blocks
    for i, name in enumerate(bolts.names):
        for k in (int(j) for j in bolts.blocks[i]):
            if b.kind[k] == DRIVEN:
                raise SceneError(
                    f"the bolt ends in block '{b.names[k]}', which is driven by a [[motion]]: "
                    'method = "dda" supports bolts between free and fixed blocks only; use '
                    'method = "dem"',
                    f"{src}[[bolt]] '{name}'",
                )


def coupled_rows(model, settings) -> int:
    """Off-diagonal element rows the springs need: bolts and bond points joining two unknown
    blocks (one row each, after the contact rows)."""
    unknown = settings["unknown"]
    n = 0
    bolts = model.bolts
    if bolts is not None:
        n += int(np.sum(unknown[bolts.blocks[:, 0]] & unknown[bolts.blocks[:, 1]]))
    bonds = model.bonds
    if bonds is not None and bonds.n_points:
        blk = bonds.block[bonds.pt_bond]
        n += int(np.sum(unknown[blk[:, 0]] & unknown[blk[:, 1]]))
    return n


def block_arrays(model, settings):
    """(bs, bc, uidx, ublk) for the model (see :mod:`rockdem.solvers.dda.blocks`)."""
    b = model.blocks
    s = model.scene.solver
    nb = b.n_blocks
    mats = {m.name: m for m in model.scene.materials}
    bs = np.zeros((nb, B.N_BS))
    bs[:, B.BS_X : B.BS_Y + 1] = b.centroid
    bs[:, B.BS_F11] = 1.0
    bs[:, B.BS_F22] = 1.0
    bs[:, B.BS_V : B.BS_V + 3] = model.velocity0
    bc = np.zeros((nb, B.N_BC))
    bc[:, B.BC_MASS] = b.mass
    bc[:, B.BC_AREA0] = b.area
    bc[:, B.BC_JXX0 : B.BC_JXY0 + 1] = B.second_moments(
        b.vertices, b.vertex_offsets, b.piece_offsets
    )
    bc[:, B.BC_RADIUS] = b.radius
    bc[:, B.BC_SIZE] = np.sqrt(b.area)
    bc[:, B.BC_ULIM] = s.g2 * b.radius
    unknown = settings["unknown"]
    for k in np.nonzero(unknown)[0]:
        m = mats[model.material_names[b.material[k]]]
        bc[k, B.BC_D11 : B.BC_D33 + 1] = B.elastic_moduli(m.young, m.poisson, s.plane)
    if model.bonds is not None and model.bonds.n_points:
        # Bonded cells are near-rigid, as RBSM cells: the Kawai springs carry the elasticity
        # (cells of modulus E in series with the springs would halve the assembly's modulus).
        cells = np.zeros(nb, bool)
        cells[model.bonds.block.ravel()] = True
        cells &= unknown
        bc[cells, B.BC_D11 : B.BC_D33 + 1] *= BONDED_CELL_STIFFENING
    ublk = np.nonzero(unknown)[0].astype(np.int64)
    uidx = np.full(nb, -1, np.int64)
    uidx[ublk] = np.arange(len(ublk))
    return bs, bc, uidx, ublk


def fixed_points(model, settings, penalty_factor_hint=None):
    """Fixed points of ``fixed_blocks = "points"``: every outline vertex of each fixed block."""
    b = model.blocks
    blocks, body, target = [], [], []
    if model.scene.solver.fixed_blocks == "points":
        for k in np.nonzero(b.kind == FIXED)[0]:
            s, e = b.outline_offsets[k], b.outline_offsets[k + 1]
            for v in b.outline_vertices[s:e]:
                blocks.append(k)
                body.append(v)
                target.append(v + b.centroid[k])
    return (
        np.asarray(blocks, np.int64),
        np.asarray(body, float).reshape(-1, 2),
        np.asarray(target, float).reshape(-1, 2),
    )


def config(model, settings, det_tol, cell) -> np.ndarray:
    s = model.scene.solver
    cfg = np.zeros(S.N_CFG)
    if model.gravity is not None:
        cfg[S.C_GX], cfg[S.C_GY] = model.gravity
    cfg[S.C_K01] = settings["k01"]
    cfg[S.C_MAX_OCI] = s.max_oci_iterations
    cfg[S.C_EXACT] = 1.0 if s.exact_rotation else 0.0
    cfg[S.C_TOL_SCALE] = OCI_FORCE_BAND / model.scene.solver.penalty
    cfg[S.C_PEN_RATIO] = s.max_penetration
    cfg[S.C_PEN_MAX] = max(model.scene.solver.penalty, PENALTY_RAISE_MAX)
    cfg[S.C_SHEAR_RATIO] = s.shear_ratio
    cfg[S.C_CG_TOL] = s.cg_tolerance
    nu = int(np.sum(settings["unknown"]))
    cfg[S.C_CG_MAXIT] = max(200, 20 * int(math.sqrt(6 * nu + 1)) * 10)
    cfg[S.C_FP_FACTOR] = FIXED_POINT_FACTOR
    cfg[S.C_MARGIN] = model.contact.margin
    cfg[S.C_CELL] = cell
    cfg[S.C_QUASI] = 1.0 if s.mode == "quasi-static" else 0.0
    cfg[S.C_UNBAL_RATIO] = s.unbalanced_ratio
    cfg[S.C_SOLVER] = {"direct": S.SOLVER_DIRECT, "cg": S.SOLVER_CG, "splu": S.SOLVER_SPLU}[
        s.linear_solver
    ]
    cfg[S.C_DET_TOL] = det_tol
    cfg[S.C_CUT] = DT_CUT
    cfg[S.C_MAX_CUTS] = MAX_CUTS
    cfg[S.C_FN_TOL] = FN_TOLERANCE
    cfg[S.C_CG_SGS] = 1.0 if s.cg_preconditioner == "sgs" else 0.0
    cfg[S.C_OVL_LIMIT] = OVERLAP_LIMIT
    cfg[S.C_KE_FACTOR] = KE_FACTOR
    b = model.blocks
    free = b.kind == FREE
    speed = KE_FLOOR_SPEED * np.sqrt(b.area[free]) / settings["dt_max"]
    cfg[S.C_KE_FLOOR] = 0.5 * float(np.sum(b.mass[free] * speed * speed))
    cfg[S.C_REV_TOL] = REVERSED_SLIP_TOL
    cfg[S.C_REV_FRAC] = REVERSED_WORK_FRACTION
    return cfg


def interaction_arrays(model, ublk, nu, cfg) -> dict:
    """Water, bolt and bond arrays of the DDA step (rockdem.solvers.dda.interactions), by the
    solver attribute names they become; dummies of zero rows when a load is undeclared.

    Parameters
    ----------
    model : Model
    ublk : (nu,) int64
        Block of each unknown.
    nu : int
        Number of unknown blocks.
    cfg : (N_CFG,) float64, in/out
        Step settings: the water flag and γw (N/m³) are set here.

    Returns
    -------
    dict
        ``w_on`` (nu,) int8, ``wload`` (max(nu, 1), 6), ``w_xs``, ``w_zs`` (n_points,) m;
        ``bolt_blocks``, ``bolt_par``, ``bolt_state`` (n_bolts, ·), ``bolt_elastic0`` (J/m);
        the bond arrays of :func:`bond_arrays`; the spring rows ``bg`` (n_rows, N_BG), ``bu``
        and ``sdrv`` (n_rows, 2) int64 (bolts first, then bond points).
    """
    b = model.blocks
    water = model.water
    out = {
        "w_on": (b.kind[ublk] == FREE).astype(np.int8),
        "wload": np.zeros((max(nu, 1), 6)),
    }
    if water is not None:
        sf = np.asarray(water.surface, float)
        out["w_xs"] = np.ascontiguousarray(sf[:, 0])
        out["w_zs"] = np.ascontiguousarray(sf[:, 1])
        cfg[S.C_WATER] = 1.0
        cfg[S.C_GAMMA_W] = float(water.unit_weight)
    else:
        out["w_xs"] = np.zeros(1)
        out["w_zs"] = np.zeros(1)
    bolts = model.bolts
    nbolt = 0 if bolts is None else len(bolts.names)
    if nbolt:
        out["bolt_blocks"] = np.ascontiguousarray(bolts.blocks, dtype=np.int64)
        out["bolt_par"] = np.ascontiguousarray(bolts.par, dtype=np.float64)
    else:
        out["bolt_blocks"] = np.zeros((0, 2), np.int64)
        out["bolt_par"] = np.zeros((0, N_BP))
    bolt_state = np.zeros((nbolt, W.N_BOLT))
    if nbolt:
        bolt_state[:, W.BT_N] = out["bolt_par"][:, BP_T0]  # the pretension
    out["bolt_state"] = bolt_state
    out["bolt_elastic0"] = bolts.initial_elastic() if nbolt else 0.0
    out.update(bond_arrays(model))
    npt = len(out["bond_state"])
    out["bg"] = np.zeros((nbolt + npt, W.N_BG))
    out["bu"] = np.full((nbolt + npt, 2), -1, np.int64)
    sdrv = np.full((nbolt + npt, 2), -1, np.int64)
    if npt:
        # A driven cell's known step displacement loads the other end (driven_loads).
        for end, key in ((0, "a"), (1, "b")):
            blk = out["bd"][key]
            sdrv[nbolt:, end] = np.where(b.kind[blk] == DRIVEN, blk, -1)
    out["sdrv"] = sdrv
    return out


def bond_arrays(model) -> dict:
    """Bond Gauss points (one spring row each after the bolts' rows): ``bd`` (the point
    arrays of ``Bonds.point_arrays``), the sorted bonded pair keys ``pair_key`` a·n_blocks + b,
    each point's pair ``pt_pair``, the scratch ``pair_count`` and ``bond_state``
    (n_points, N_BOND) with ``BD_TBREAK`` NaN (intact)."""
    b = model.blocks
    bonds = model.bonds
    npt = 0 if bonds is None else bonds.n_points
    if npt:
        pa = bonds.point_arrays(b.centroid)
        bd = {k: np.ascontiguousarray(v) for k, v in pa.items()}
        keys = pa["a"] * b.n_blocks + pa["b"]
        pair_key, pt_pair = np.unique(keys, return_inverse=True)
        pt_pair = pt_pair.astype(np.int64)
    else:
        z2 = np.zeros((0, 2))
        zi = np.zeros(0, np.int64)
        bd = {
            "a": zi, "b": zi.copy(), "ra": z2, "rb": z2.copy(), "normal": z2.copy(),
            "w": np.zeros(0), "kn": np.zeros(0), "ks": np.zeros(0),
            "strength": np.zeros((0, 5)),
        }  # fmt: skip
        pair_key = np.zeros(0, np.int64)
        pt_pair = np.zeros(0, np.int64)
    bond_state = np.zeros((npt, W.N_BOND))
    bond_state[:, W.BD_TBREAK] = np.nan
    return {
        "bd": bd,
        "pair_key": pair_key,
        "pt_pair": pt_pair,
        "pair_count": np.zeros(len(pair_key), np.int64),
        "bond_state": bond_state,
    }
