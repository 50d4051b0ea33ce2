"""Hand-made 3D contact rows and block states for the dem3d kernel tests."""

import numpy as np

from rockdem.core.codes import FIXED, FREE
from rockdem.core.layout import CI_BLOCK_A, CI_BLOCK_B, CI_JOINT, CI_PAIR, CI_VERTEX, N_CFLAG
from rockdem.core.layout3d import (
    CG3_AREA,
    CG3_GAP,
    CG3_NX,
    CG3_PX,
    N_CGEO3,
    N_CHIST3,
    N_CINT,
)
from rockdem.laws import get_law
from rockdem.solvers.dem3d import state as S


def coulomb_params(kn=1e9, ks=5e8, friction=30.0, **extra):
    law = get_law("coulomb")
    values = law.validate({"kn": kn, "ks": ks, "friction": friction, **extra}, "test")
    return np.array([law.pack(values)])


class Rows:
    """n contact rows in the 3D layout."""

    def __init__(self, n):
        self.cint = np.zeros((n, N_CINT), np.int64)
        self.cgeo = np.zeros((n, N_CGEO3))
        self.chist = np.zeros((n, N_CHIST3))
        self.cflag = np.zeros((n, N_CFLAG), np.int8)

    def set(self, c, a, b, point, normal, gap, area, joint=0):
        self.cint[c, CI_PAIR] = min(a, b) * 100 + max(a, b)
        self.cint[c, CI_VERTEX] = c
        self.cint[c, CI_BLOCK_A] = a
        self.cint[c, CI_BLOCK_B] = b
        self.cint[c, CI_JOINT] = joint
        nrm = np.asarray(normal, float)
        self.cgeo[c, CG3_PX : CG3_PX + 3] = point
        self.cgeo[c, CG3_NX : CG3_NX + 3] = nrm / np.linalg.norm(nrm)
        self.cgeo[c, CG3_GAP] = gap
        self.cgeo[c, CG3_AREA] = area

    def arrays(self):
        return self.cint, self.cgeo, self.chist, self.cflag


class Bodies:
    """nb blocks' state and constants packed for the dem3d kernels."""

    def __init__(self, centroids, mass=None, inertia=None, kinds=None, dt=1e-4):
        nb = len(centroids)
        self.pos = np.zeros((nb, 7))
        self.pos[:, :3] = centroids
        self.pos[:, 3] = 1.0
        self.vel = np.zeros((nb, 6))
        self.mom = np.zeros((nb, 3))
        self.vmid = np.zeros((nb, 6))
        self.frc = np.zeros((nb, 6))
        self.sim = np.zeros(S.N_SIM)
        self.sim[S.S_DT] = dt
        self.sim[S.S_DT_PREV] = dt
        self.isim = np.zeros(S.N_ISIM, np.int64)
        self.acc = np.zeros(S.N_ACC)
        self.cfg = np.zeros(S.N_CFG)
        self.mass = np.full(nb, 1000.0) if mass is None else np.asarray(mass, float)
        self.inertia = np.full((nb, 3), 100.0) if inertia is None else np.asarray(inertia, float)
        self.kind = np.full(nb, FREE, np.int64) if kinds is None else np.asarray(kinds, np.int64)
        free = self.kind == FREE
        self.inv_m = np.where(free, 1.0 / self.mass, 0.0)
        self.state = S.pack_state(
            self.sim, self.isim, self.acc, self.pos, self.vel, self.mom, self.vmid, self.frc,
            self.pos.copy(), self.pos[:, :3].copy(),
        )  # fmt: skip
        self.blocks = S.pack_blocks(
            self.mass, self.inertia, self.inv_m, self.kind, np.ones(nb), np.ones(nb),
            np.zeros(nb, np.int64),
        )  # fmt: skip


__all__ = ["FIXED", "FREE", "Bodies", "Rows", "coulomb_params"]
