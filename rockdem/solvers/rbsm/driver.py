"""Static rigid-body–spring model (Kawai 1978) with event-by-event breaking: ``method = "rbsm"``.

Unknowns: small displacements u = [ux, uy, θ] of every block (3 DOF, about the initial
centroids). Bond Gauss points are linear springs (see :mod:`rockdem.solvers.rbsm.kernels`);
K = Σ_points w Lᵀ C L is assembled in compiled code as COO triplets and summed into a CSC matrix
whose pattern is computed once (scipy ``splu`` factorises it).

Boundary conditions and loads (all functions of the pseudo-time t ∈ [0, duration]):

* ``fixed`` blocks: u = 0.
* driven blocks (``motion = {velocity = [[t, vx, vy], ...]}``): prescribed displacement
  u(t) = ∫₀ᵗ v dt (θ = 0); acceleration tables are refused.
* gravity: the body force m g on every free block, applied in full from t = 0.
* ``[[load]]`` tables: a total force F(t) shared by blocks in proportion to their areas.

``advance(t)`` moves the loads from their committed value to those at t. Between two events
everything is linear, so the path is followed event by event: the trial solution at the end
of the increment gives, for every intact Gauss point, the fraction η of the increment at which
its stress reaches the tension cut-off or the Mohr–Coulomb envelope; the increment is scaled to
the smallest η, the most critical point breaks (one point per event, the first on exact ties),
and the model is re-solved at that same load; points that are then over their strength break
one at a time, the most critical first, each followed by a re-solve, until the state is
admissible; then the rest of the increment follows. Broken points are frictional contacts,
solved by an active-set iteration (open / stick / slip with the committed plastic slip as
reference; the slip tangent is non-symmetric). A broken point never heals. The static solver
does no contact detection: only bonded faces interact (small displacements). Displacements
larger than 10 % of the model size, or a singular matrix (a block no longer held), stop the run
with status ``COLLAPSE``.

History columns are the standard ones (velocities are zero: there is no time); the bond
Gauss points are the solver's ``contacts()`` (state 3 intact, 0 open, 1 stick, 2 slip broken —
the DEM contact state codes plus 3), so contact frames show the bond state; ``ledger()`` lists
the break events; :meth:`RbsmSolver.bond_states` gives the per-bond state.
"""

from __future__ import annotations

import math
import time as wallclock

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import splu

from rockdem.core.errors import SceneError
from rockdem.geometry.blocks import FREE
from rockdem.interactions.bonds import ST_C, ST_C_R, ST_FT, ST_TAN_PHI, ST_TAN_PHI_R
from rockdem.model.model import Model
from rockdem.solvers.base import Solver
from rockdem.solvers.rbsm import kernels as RK

OK = 0
#: The structure cannot carry the load: singular stiffness (a block is no longer held) or
#: displacements beyond the small-displacement range.
COLLAPSE = 20
#: The active-set iteration of the broken points did not converge.
NO_CONVERGENCE = 21
#: More break events than MAX_EVENTS in one advance().
TOO_MANY_EVENTS = 22

#: Relative stiffness of an open broken spring (regularises a detached block).
OPEN_EPS = 1e-9
#: Failure-index tolerance: a point within it of its strength counts as failing.
TIE = 1e-6
MAX_ACTIVE_ITER = 100
#: Gap (relative to the model size) within which a broken point keeps its open / closed state.
GAP_TOL = 1e-10
#: Accepted error of the failure index at an event located on a non-linear path.
EVENT_TOL = 1e-3
MAX_EVENTS = 200_000
#: Largest displacement accepted, relative to the model size (small-displacement theory).
MAX_DISPLACEMENT = 0.1

#: Per-bond state codes of bond_states().
BOND_INTACT, BOND_PARTLY_BROKEN, BOND_BROKEN = 0, 1, 2
#: contacts()["state"] of a bond point (DEM codes 0 open, 1 stick, 2 slip; 3 intact).
_CONTACT_STATE = np.array([3, 0, 1, 2, 0], np.int64)


def failure_index(sn, ts, ft, c, tan_phi):
    """max(−σn/ft, (|τ| − σn tan φ)/c): ≥ 1 means the point's strength is exceeded."""
    with np.errstate(divide="ignore", invalid="ignore"):
        it = np.where(ft > 0.0, -sn / ft, np.where(sn < 0.0, np.inf, 0.0))
        excess = np.abs(ts) - sn * tan_phi
        ish = np.where(
            np.isinf(c), 0.0, np.where(c > 0.0, excess / c, np.where(excess > 0, np.inf, 0.0))
        )
    return np.maximum(np.nan_to_num(it, nan=0.0), np.nan_to_num(ish, nan=0.0))


def first_crossing(s0, t0, s1, t1, ft, c, tan_phi):
    """Fraction η ∈ [0, ∞) of the linear path (s0, t0) → (s1, t1) at which each point first
    reaches its tension cut-off or Mohr–Coulomb envelope (inf: never on this line)."""
    ds = s1 - s0
    dt = t1 - t0
    eta = np.full(len(s0), np.inf)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        m = (ds < 0.0) & np.isfinite(ft)
        e = np.where(m, (-ft - s0) / ds, np.inf)
        eta = np.minimum(eta, np.where(m, np.maximum(e, 0.0), np.inf))
        fin = np.isfinite(c)
        for s in (1.0, -1.0):
            den = s * dt - ds * tan_phi
            num = c + s0 * tan_phi - s * t0
            m = fin & (den > 0.0)
            e = np.where(m, num / den, np.inf)
            eta = np.minimum(eta, np.where(m, np.maximum(e, 0.0), np.inf))
    return eta


def _velocity_displacement(tab: np.ndarray, t: float) -> np.ndarray:
    """∫₀ᵗ v dt of a piecewise-linear velocity table [[t, vx, vy], ...] (ends held), exact."""
    times = tab[:, 0]
    inner = times[(times > min(0.0, t)) & (times < max(0.0, t))]
    knots = np.unique(np.concatenate([[0.0, t], inner]))
    vx = np.interp(knots, times, tab[:, 1])
    vy = np.interp(knots, times, tab[:, 2])
    dk = np.diff(knots)
    d = np.array([np.sum(0.5 * (vx[1:] + vx[:-1]) * dk), np.sum(0.5 * (vy[1:] + vy[:-1]) * dk)])
    return d if t >= 0.0 else -d


class RbsmSolver(Solver):
    """Static RBSM run driven by the runner's output events (see module docstring).

    Parameters
    ----------
    model : Model

    Raises
    ------
    SceneError
        No bonds, damping declared, acceleration motion tables, or a free block not connected
        through bonds to a fixed or driven block.
    """

    method = "rbsm"

    def __init__(self, model: Model):
        t0 = wallclock.perf_counter()
        self.model = model
        scene = model.scene
        src = f"{scene.source}: " if scene.source else ""
        bonds = model.bonds
        b = model.blocks
        nb = b.n_blocks
        if bonds is None or bonds.n_bonds == 0:
            raise SceneError(
                "the static RBSM solver needs bonds: no face is shared by blocks whose "
                "materials have a [[bond]]",
                f"{src}[solver]",
            )
        if scene.solver.local_damping > 0.0:
            raise SceneError(
                "key 'damping' has no meaning for the static RBSM solver; remove it",
                f"{src}[solver]",
            )
        for blk in scene.blocks:
            if blk.motion is not None and blk.motion.kind != "velocity":
                raise SceneError(
                    "the static RBSM solver prescribes displacements u(t) = ∫ v dt: give the "
                    "motion as a 'velocity' table",
                    f"{src}[[block]] '{blk.name}'.motion",
                )
        self.pos = np.zeros((nb, 3))
        self.pos[:, :2] = b.centroid
        self.pos0 = b.centroid.copy()
        self.vmid = np.zeros((nb, 3))
        self.u = np.zeros((nb, 3))
        self.dt = scene.solver.dt or scene.solver.duration / 100.0
        self.compute_seconds = 0.0
        self._time = 0.0
        self._solves = 0
        self._active_iters = 0
        self._unconverged = 0
        self._bad_block = -1
        self._message = ""
        # --- points --------------------------------------------------------------------
        p = bonds.point_arrays(b.centroid)
        self.p = p
        self.n_points = bonds.n_points
        st = p["strength"]
        self.ft = np.ascontiguousarray(st[:, ST_FT])
        self.coh = np.ascontiguousarray(st[:, ST_C])
        self.tan_phi = np.ascontiguousarray(st[:, ST_TAN_PHI])
        self.tan_r = np.ascontiguousarray(st[:, ST_TAN_PHI_R])
        self.c_r = np.ascontiguousarray(st[:, ST_C_R])
        npt = self.n_points
        self.pstate = np.zeros(npt, np.int8)
        self.sdir = np.zeros(npt)
        self.dp = np.zeros(npt)
        self.dn = np.zeros(npt)
        self.ds = np.zeros(npt)
        self.sn = np.zeros(npt)
        self.ts = np.zeros(npt)
        self.break_time = np.full(npt, np.nan)
        self.events: list[dict] = []
        # --- DOFs ----------------------------------------------------------------------
        free_block = b.kind == FREE
        self.free_dof = np.repeat(free_block, 3)
        self._check_connected(free_block, src)
        n_dof = 3 * nb
        self.dofmap = np.full(n_dof, -1, np.int64)
        self.dofmap[self.free_dof] = np.arange(int(self.free_dof.sum()))
        self._rows = np.zeros(36 * npt, np.int64)
        self._cols = np.zeros(36 * npt, np.int64)
        self._vals = np.zeros(36 * npt)
        self._pattern()
        # --- loads ---------------------------------------------------------------------
        self._mass = b.mass
        world = b.outline_vertices + np.repeat(b.centroid, np.diff(b.outline_offsets), axis=0)
        ext = world.max(axis=0) - world.min(axis=0)
        self.size = float(np.hypot(*ext))
        self._drv = {
            model.blocks.index(blk.name): np.asarray(blk.motion.table, float)
            for blk in scene.blocks
            if blk.motion is not None
        }
        self.F = np.zeros((nb, 3))
        self.uc = np.zeros((nb, 3))
        self._P = np.zeros((nb, 3))  # −(spring forces): load carried, for the work
        self._work = 0.0
        self._lu_key = None
        self._lu = None
        self.path: list[tuple] = []  # (t, reaction of every non-free block (n_c, 3))
        self.setup_seconds = wallclock.perf_counter() - t0
        # Equilibrium under the loads at t = 0 (gravity, load tables at t = 0).
        self.status0 = self._advance_loads(0.0)
        self.compute_seconds = wallclock.perf_counter() - t0 - self.setup_seconds

    # ------------------------------------------------------------------ setup helpers
    def _check_connected(self, free_block: np.ndarray, src: str) -> None:
        from scipy.sparse.csgraph import connected_components

        b = self.model.blocks
        nb = b.n_blocks
        blk = self.model.bonds.block
        g = sp.coo_matrix((np.ones(len(blk)), (blk[:, 0], blk[:, 1])), shape=(nb, nb))
        _, label = connected_components(g, directed=False)
        held = np.zeros(label.max() + 1, bool)
        held[label[~free_block]] = True
        bad = np.flatnonzero(free_block & ~held[label])
        if len(bad):
            raise SceneError(
                f"block '{b.names[bad[0]]}' (and {len(bad) - 1} other free block(s)) is not "
                "connected through bonds to a fixed or driven block; the static RBSM solver "
                "needs every free block held (add a fixed block bonded to the model, or a "
                "[[bond]] for the missing material pair)",
                f"{src}[solver]",
            )

    def _pattern(self) -> None:
        """CSC pattern of the free–free block once: every assembly only sums values into it."""
        p = self.p
        RK.assemble_coo(
            p["a"], p["b"], p["ra"], p["rb"], p["normal"], p["w"], p["kn"], p["ks"],
            self.pstate, self.sdir, self.tan_r, OPEN_EPS, self._rows, self._cols, self._vals,
        )  # fmt: skip
        r = self.dofmap[self._rows]
        c = self.dofmap[self._cols]
        ff = (r >= 0) & (c >= 0)
        self._ff = np.flatnonzero(ff)
        self._fc = np.flatnonzero((r >= 0) & (c < 0))
        n = int(self.free_dof.sum())
        self.n_free = n
        key = c[ff] * n + r[ff]
        uniq, inv = np.unique(key, return_inverse=True)
        self._inv = inv
        self._nnz = len(uniq)
        self._indices = (uniq % n).astype(np.int32)
        cols = uniq // n
        self._indptr = np.searchsorted(cols, np.arange(n + 1)).astype(np.int32)

    # ------------------------------------------------------------------ loads
    def _loads(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """External forces on the blocks (n, 3) and prescribed displacements (n, 3) at t."""
        m = self.model
        nb = m.blocks.n_blocks
        F = np.zeros((nb, 3))
        if m.gravity is not None:
            F[:, 0] = self._mass * m.gravity[0]
            F[:, 1] = self._mass * m.gravity[1]
        if m.loads is not None:
            F += m.loads.forces(t, nb)
        uc = np.zeros((nb, 3))
        for k, tab in self._drv.items():
            uc[k, :2] = _velocity_displacement(tab, t)
        return F, uc

    # ------------------------------------------------------------------ linear algebra
    def _factor(self, state: np.ndarray, sdir: np.ndarray):
        key = (state.tobytes(), sdir.tobytes())
        if self._lu_key == key:
            return self._lu
        p = self.p
        RK.assemble_coo(
            p["a"], p["b"], p["ra"], p["rb"], p["normal"], p["w"], p["kn"], p["ks"],
            state, sdir, self.tan_r, OPEN_EPS, self._rows, self._cols, self._vals,
        )  # fmt: skip
        data = np.bincount(self._inv, weights=self._vals[self._ff], minlength=self._nnz)
        K = sp.csc_matrix((data, self._indices, self._indptr), shape=(self.n_free, self.n_free))
        self._solves += 1
        try:
            if np.any(state == RK.SLIP):  # non-symmetric tangent: partial pivoting
                lu = splu(K, permc_spec="COLAMD")
            else:  # symmetric positive definite: minimum degree on K, diagonal pivots
                lu = splu(
                    K,
                    permc_spec="MMD_AT_PLUS_A",
                    diag_pivot_thresh=0.0,
                    options={"SymmetricMode": True},
                )
        except RuntimeError:
            lu = None
        self._lu_key = key
        self._lu = lu
        return lu

    def _solve(self, state, sdir, F, uc):
        """Displacements with the point states fixed, or None (singular / too large)."""
        lu = self._factor(state, sdir)
        if lu is None:
            return None
        p = self.p
        # Constant forces of stick (plastic slip) and slip (residual cohesion) points: the
        # spring forces at zero deformation.
        zero = np.zeros(self.n_points)
        sn0 = np.zeros(self.n_points)
        ts0 = np.zeros(self.n_points)
        RK.point_stress(
            zero, zero, state, sdir, self.dp, p["kn"], p["ks"], self.tan_r, self.c_r, sn0, ts0
        )
        G = np.zeros_like(F)
        RK.spring_forces(p["a"], p["b"], p["ra"], p["rb"], p["normal"], p["w"], sn0, ts0, G)
        rhs = (F + G).ravel()
        ucf = uc.ravel()
        r = self.dofmap[self._rows[self._fc]]
        rhs_f = rhs[self.free_dof].copy()
        np.subtract.at(rhs_f, r, self._vals[self._fc] * ucf[self._cols[self._fc]])
        x = lu.solve(rhs_f)
        u = ucf.copy()
        u[self.free_dof] = x
        u = u.reshape(-1, 3)
        if not np.all(np.isfinite(u)):
            return None
        if np.max(np.abs(u[:, :2])) > MAX_DISPLACEMENT * self.size:
            self._bad_block = int(np.argmax(np.max(np.abs(u[:, :2]), axis=1)))
            return None
        return u

    def _classify(self, dn, ds, state, sdir):
        """States of the broken points consistent with a deformation (intact points unchanged)
        and, per point, how much the assumed state was violated (N/m; 0: consistent)."""
        new = state.copy()
        sd = sdir.copy()
        brk = state != RK.INTACT
        kn, ks, w = self.p["kn"], self.p["ks"], self.p["w"]
        was_open = state == RK.OPEN
        # Hysteresis of GAP_TOL × model size: round-off gaps never flip a point.
        g = GAP_TOL * self.size
        opened = brk & np.where(was_open, dn > -g, dn > g)
        closed = brk & ~opened
        sn = -kn * dn
        lim = np.maximum(self.c_r + self.tan_r * sn, 0.0)
        tau = ks * (ds - self.dp)
        tol = 1e-9 * lim + ks * g
        was_slip = state == RK.SLIP
        slip = closed & np.where(was_slip, np.abs(tau) > lim - tol, np.abs(tau) > lim + tol)
        new[opened] = RK.OPEN
        new[closed & ~slip] = RK.STICK
        new[slip] = RK.SLIP
        sd[slip] = np.sign(tau[slip])
        viol = np.zeros(self.n_points)
        viol[brk & was_open & ~opened] = -sn[brk & was_open & ~opened]  # penetrates
        m = brk & ~was_open & opened
        viol[m] = -sn[m]  # a closed spring in tension
        m = brk & (state == RK.STICK) & slip
        viol[m] = np.abs(tau[m]) - lim[m]
        m = brk & (state == RK.SLIP) & (closed & ~slip)
        viol[m] = lim[m] - np.abs(tau[m])
        m = brk & (state == RK.SLIP) & slip & (sd != sdir)
        viol[m] = 2.0 * lim[m]
        return new, sd, viol * w

    def _equilibrium(self, F, uc):
        """Solve with the active-set iteration of the broken points: all violated states are
        changed at once for the first iterations, then only the most violated one (which stops
        the chatter of interacting points). Returns (u, state, sdir, dn, ds), or None when the
        structure cannot carry the load. An iteration that has not converged after
        MAX_ACTIVE_ITER solves keeps its last state (counted in the ledger)."""
        state = self.pstate.copy()
        sdir = self.sdir.copy()
        p = self.p
        dn = np.zeros(self.n_points)
        ds = np.zeros(self.n_points)
        for it in range(MAX_ACTIVE_ITER):
            u = self._solve(state, sdir, F, uc)
            if u is None:
                return None
            RK.point_deformation(u, p["a"], p["b"], p["ra"], p["rb"], p["normal"], dn, ds)
            if not np.any(state != RK.INTACT):
                return u, state, sdir, dn, ds
            new, sd, viol = self._classify(dn, ds, state, sdir)
            changed = (new != state) | (sd != sdir)
            if not changed.any():
                return u, state, sdir, dn, ds
            self._active_iters += 1
            if it < 6:
                state, sdir = new, sd
            else:
                k = int(np.argmax(np.where(changed, viol, -np.inf)))
                state = state.copy()
                sdir = sdir.copy()
                state[k], sdir[k] = new[k], sd[k]
        self._unconverged += 1
        return u, state, sdir, dn, ds

    def _stress(self, dn, ds, state, sdir):
        sn = np.zeros(self.n_points)
        ts = np.zeros(self.n_points)
        p = self.p
        RK.point_stress(
            dn, ds, state, sdir, self.dp, p["kn"], p["ks"], self.tan_r, self.c_r, sn, ts
        )
        return sn, ts

    def _commit(self, u, state, sdir, dn, ds, F, uc, t):
        p = self.p
        self.pstate[:] = state
        self.sdir[:] = sdir
        sn, ts = self._stress(dn, ds, state, sdir)
        slip = state == RK.SLIP
        self.dp[slip] = ds[slip] - ts[slip] / p["ks"][slip]
        opened = state == RK.OPEN
        self.dp[opened] = ds[opened]
        self.sn, self.ts, self.dn, self.ds = sn, ts, dn.copy(), ds.copy()
        S = np.zeros_like(u)
        RK.spring_forces(p["a"], p["b"], p["ra"], p["rb"], p["normal"], p["w"], sn, ts, S)
        P = -S
        self._work += 0.5 * float(np.sum((P + self._P) * (u - self.u)))
        self._P = P
        self.u = u
        self.F = F
        self.uc = uc
        self.pos[:, :2] = self.pos0 + u[:, :2]
        self.pos[:, 2] = u[:, 2]
        self.path.append((t, (P - F)[self.model.blocks.kind != FREE].copy()))

    # ------------------------------------------------------------------ stepping
    @property
    def time(self) -> float:
        return self._time

    @property
    def steps(self) -> int:
        return self._solves

    def advance(self, t_target: float, max_dt: float | None = None, **_pause) -> int:
        """Equilibrium path from the committed state to the loads at ``t_target``; status."""
        if self.status0 != OK:
            return self.status0
        t_start = wallclock.perf_counter()
        status = OK
        step = max_dt or self.model.scene.solver.dt
        n = 1 if step is None else max(1, math.ceil((t_target - self._time) / step - 1e-12))
        t0 = self._time
        for k in range(1, n + 1):
            status = self._advance_loads(t0 + (t_target - t0) * k / n)
            if status != OK:
                break
        self.compute_seconds += wallclock.perf_counter() - t_start
        return status

    def _advance_loads(self, t1: float) -> int:
        """Event-by-event path from the committed loads (at self._time) to those at t1."""
        t0 = self._time
        F0, uc0 = self.F.copy(), self.uc.copy()
        F1, uc1 = self._loads(t1)
        intact_any = True
        lam = 0.0
        events = 0

        def target(x):
            return F0 + x * (F1 - F0), uc0 + x * (uc1 - uc0), t0 + x * (t1 - t0)

        while True:
            res = self._equilibrium(F1, uc1)
            if res is None:
                self._time = target(lam)[2]
                return COLLAPSE
            u1, st1, sd1, dn1, ds1 = res
            intact = self.pstate == RK.INTACT
            intact_any = bool(intact.any())
            eta = np.inf
            if intact_any:
                s1, t1s = self._stress(dn1, ds1, st1, sd1)
                e = first_crossing(
                    self.sn[intact], self.ts[intact], s1[intact], t1s[intact],
                    self.ft[intact], self.coh[intact], self.tan_phi[intact],
                )  # fmt: skip
                eta = float(e.min()) if len(e) else np.inf
            if eta > 1.0:
                self._commit(u1, st1, sd1, dn1, ds1, F1, uc1, t1)
                self._time = t1
                return OK
            lam_e = lam + eta * (1.0 - lam)
            Fe, uce, te = target(lam_e)
            if np.array_equal(st1, self.pstate) and np.array_equal(sd1, self.sdir):
                # Linear between the committed state and the trial: interpolate exactly.
                ue = self.u + eta * (u1 - self.u)
                dne = self.dn + eta * (dn1 - self.dn)
                dse = self.ds + eta * (ds1 - self.ds)
                ste, sde = st1, sd1
            else:
                res = self._locate_event(lam, lam_e, target)
                if res is None:
                    self._time = target(lam)[2]
                    return COLLAPSE
                lam_e, ue, ste, sde, dne, dse = res
                Fe, uce, te = target(lam_e)
            self._commit(ue, ste, sde, dne, dse, Fe, uce, te)
            lam = lam_e
            # Break the most critical points and re-solve at this load until admissible.
            while True:
                intact = self.pstate == RK.INTACT
                if not intact.any():
                    break
                idx = failure_index(
                    self.sn[intact], self.ts[intact], self.ft[intact], self.coh[intact],
                    self.tan_phi[intact],
                )  # fmt: skip
                worst = float(idx.max())
                if worst < 1.0 - TIE:
                    break
                # The most critical point only (the first on exact ties): event by event.
                crit = np.flatnonzero(intact)[[int(np.argmax(idx))]]
                self._break(crit, te)
                events += len(crit)
                if events > MAX_EVENTS:
                    self._time = te
                    self._message = f"more than {MAX_EVENTS} break events in one load step"
                    return TOO_MANY_EVENTS
                res = self._equilibrium(Fe, uce)
                if res is None:
                    self._time = te
                    return COLLAPSE
                self._commit(*res, Fe, uce, te)
            self._time = te

    def _worst(self, res) -> float:
        u, st, sd, dn, ds = res
        sn, ts = self._stress(dn, ds, st, sd)
        intact = self.pstate == RK.INTACT
        return float(
            failure_index(
                sn[intact], ts[intact], self.ft[intact], self.coh[intact], self.tan_phi[intact]
            ).max()
        )

    def _locate_event(self, lam0, lam1, target):
        """Load factor of the next failure when broken points change state on the way (the path
        is then not linear): regula falsi on the largest failure index of the intact points, to
        EVENT_TOL (at most 8 equilibria; the last one above the strength is accepted otherwise,
        an overshoot of the strength). Returns (lam, u, state, sdir, dn, ds) or None."""
        lo = lam0
        f_lo = self._worst((self.u, self.pstate, self.sdir, self.dn, self.ds))
        hi = f_hi = None
        lam = lam1
        below = above = None
        for _ in range(8):
            F, uc, _t = target(lam)
            res = self._equilibrium(F, uc)
            if res is None:
                return None
            f = self._worst(res)
            if f <= 1.0 + EVENT_TOL:
                below = (lam, *res)
                if f >= 1.0 - EVENT_TOL or lam == lam1:
                    return below
                lo, f_lo = lam, f
            else:
                above = (lam, *res)
                hi, f_hi = lam, f
            if hi is None:
                return below
            lam = lo + (hi - lo) * (1.0 - f_lo) / max(f_hi - f_lo, 1e-300)
            lam = min(max(lam, lo + 1e-3 * (hi - lo)), hi - 1e-3 * (hi - lo))
        return above if above is not None else below

    def _break(self, pts: np.ndarray, t: float) -> None:
        b = self.model.blocks
        bonds = self.model.bonds
        it = np.where(self.ft[pts] > 0, -self.sn[pts] / self.ft[pts], np.inf)
        for k, tension_index in zip(pts, it, strict=True):
            tension = self.sn[k] < 0.0 and tension_index >= 1.0 - TIE
            self.pstate[k] = RK.OPEN if self.dn[k] > 0.0 else RK.SLIP
            self.sdir[k] = 1.0 if self.ts[k] >= 0.0 else -1.0
            self.dp[k] = self.ds[k] if self.dn[k] > 0.0 else 0.0
            self.break_time[k] = t
            bond = int(bonds.pt_bond[k])
            ia, ib = bonds.block[bond]
            self.events.append(
                {
                    "time": float(t),
                    "point": int(k),
                    "bond": bond,
                    "blocks": [b.names[ia], b.names[ib]],
                    "mode": "tension" if tension else "shear",
                    "x": float(bonds.pt_xy[k, 0]),
                    "y": float(bonds.pt_xy[k, 1]),
                    "normal_stress": float(self.sn[k]),
                    "shear_stress": float(self.ts[k]),
                }
            )

    # ------------------------------------------------------------------ reporting
    def reactions(self) -> np.ndarray:
        """Force [Fx, Fy, M] the supports apply to every block (zero on free blocks), (n, 3)."""
        R = self._P - self.F
        R[self.model.blocks.kind == FREE] = 0.0
        return R

    def bond_states(self) -> np.ndarray:
        """Per bond: BOND_INTACT, BOND_PARTLY_BROKEN (one Gauss point broken) or BOND_BROKEN."""
        broken = (self.pstate != RK.INTACT).reshape(-1, 2).sum(axis=1)
        return np.where(broken == 0, BOND_INTACT, np.where(broken == 1, BOND_PARTLY_BROKEN, 2))

    def _bond_outputs(self):
        """Per bond: state, broken points, normal and shear force (N/m, Σ w σ over its points)."""
        w = self.p["w"]
        fn = (w * self.sn).reshape(-1, 2).sum(axis=1)
        fs = (w * self.ts).reshape(-1, 2).sum(axis=1)
        broken = (self.pstate != RK.INTACT).reshape(-1, 2).sum(axis=1)
        return self.bond_states(), broken, fn, fs

    def bond_frame(self):
        """Bond lines for a VTK frame (rockdem.solvers.rbsm.cells.bond_frame_data)."""
        from rockdem.solvers.rbsm.cells import bond_frame_data

        states, broken, fn, fs = self._bond_outputs()
        return bond_frame_data(self.model, self.pos, states, broken, fn, fs)

    def bond_table(self) -> str:
        """Text of bonds.csv (rockdem.solvers.rbsm.cells.bond_table_csv)."""
        from rockdem.solvers.rbsm.cells import bond_table_csv

        mode = np.zeros(self.n_points, np.int64)
        for e in self.events:
            mode[e["point"]] = 1 if e["mode"] == "tension" else 2
        states, _broken, fn, fs = self._bond_outputs()
        return bond_table_csv(self.model, states, self.break_time, mode, fn, fs)

    def failure_message(self, status: int) -> str:
        when = f"at t = {self._time:.6g} (load step)"
        if status == COLLAPSE:
            b = self.model.blocks
            who = f" (block '{b.names[self._bad_block]}')" if self._bad_block >= 0 else ""
            return (
                f"{when} the structure cannot carry the load: a block is no longer held or "
                f"the displacements left the small-displacement range{who}; "
                f"{len(self.events)} bond points had broken"
            )
        return f"{when} {self._message or f'status {status}'}"

    def state_columns(self) -> dict:
        return {
            "x": self.pos[:, 0].copy(),
            "y": self.pos[:, 1].copy(),
            "rotation": self.pos[:, 2].copy(),
            "vx": self.vmid[:, 0].copy(),
            "vy": self.vmid[:, 1].copy(),
            "omega": self.vmid[:, 2].copy(),
            "bonds_broken": self._broken_per_block(),
        }

    def _broken_per_block(self) -> np.ndarray:
        """Broken bond points on each block's faces (history column ``bonds_broken``)."""
        broken = self.pstate != RK.INTACT
        nb = self.model.blocks.n_blocks
        p = self.p
        count = np.bincount(p["a"][broken], minlength=nb) + np.bincount(
            p["b"][broken], minlength=nb
        )
        return count.astype(np.float64)

    def contacts(self) -> dict:
        """The bond Gauss points (current positions), with bond state and stresses."""
        p = self.p
        bonds = self.model.bonds
        u = self.u
        a = p["a"]
        point = (
            bonds.pt_xy + u[a, :2] + u[a, 2:3] * np.column_stack([-p["ra"][:, 1], p["ra"][:, 0]])
        )
        n = p["normal"]
        t = np.column_stack([-n[:, 1], n[:, 0]])
        force_a = -(p["w"][:, None] * (self.sn[:, None] * n - self.ts[:, None] * t))
        return {
            "point": point,
            "normal": -n.copy(),  # from b to a, like the DEM contacts
            "gap": self.dn.copy(),
            "length": p["w"].copy(),
            "force": force_a,
            "state": _CONTACT_STATE[self.pstate],
            "block_a": a.copy(),
            "block_b": p["b"].copy(),
            "normal_stress": self.sn.copy(),
            "shear_stress": self.ts.copy(),
            "shear_displacement": self.ds.copy(),
        }

    def energy(self) -> dict:
        p = self.p
        closed = self.pstate != RK.OPEN
        elastic = float(
            np.sum(
                p["w"][closed]
                * (
                    0.5 * self.sn[closed] ** 2 / p["kn"][closed]
                    + 0.5 * self.ts[closed] ** 2 / p["ks"][closed]
                )
            )
        )
        return {
            "elastic": elastic,
            "external_work": self._work,
            "dissipated": self._work - elastic,
        }

    def ledger(self) -> dict:
        bonds = self.model.bonds
        bs = self.bond_states()
        modes = [e["mode"] for e in self.events]
        return {
            "dt": self.dt,
            "solves": self._solves,
            "active_set_iterations": self._active_iters,
            "unconverged_equilibria": self._unconverged,
            "n_bonds": int(bonds.n_bonds),
            "n_bond_points": int(self.n_points),
            "broken_points": int(np.sum(self.pstate != RK.INTACT)),
            "broken_points_tension": modes.count("tension"),
            "broken_points_shear": modes.count("shear"),
            "bonds_intact": int(np.sum(bs == BOND_INTACT)),
            "bonds_partly_broken": int(np.sum(bs == BOND_PARTLY_BROKEN)),
            "bonds_broken": int(np.sum(bs == BOND_BROKEN)),
            "break_events": self.events[:10000],
            "max_displacement": float(np.max(np.abs(self.u[:, :2]))) if len(self.u) else 0.0,
        }


__all__ = ["RbsmSolver", "COLLAPSE", "failure_index", "first_crossing"]
