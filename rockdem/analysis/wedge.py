"""Wedge failure of a rock slope by limit equilibrium (Hoek & Bray), 3D, vector method.

A tetrahedral wedge rests on two joint planes 1 and 2 that intersect along a line daylighting in
the slope face; the face and the upper slope surface close it. With the weight W (N), the normal
reactions N1, N2 (N) of the planes and uplift forces U1, U2 (N) of water on them, equilibrium
normal to the line of intersection (unit vector i, pointing down the line) gives

    N1 n1 + N2 n2 = −(W − (W · i) i)        (n1, n2: upward unit normals of the planes)

and the factor of safety for sliding along the line is

    FS = [(N1 − U1) tan φ1 + (N2 − U2) tan φ2 + c1 A1 + c2 A2] / (W · i)

with A1, A2 the areas of the wedge's faces on the planes (m²). When one reaction is negative the
wedge lifts off that plane and slides down the dip of the other alone (planar sliding on it):
FS = [(N − U) tan φ + c A] / |W − (W · n) n| with N = −W · n. Dry cohesionless sliding along the
line accelerates at a = [W · i − N1 tan φ1 − N2 tan φ2] / m (:func:`wedge_sliding_acceleration`).

Water (Hoek & Bray): the wedge is impermeable, water enters along the traces of the planes on the
upper surface and leaves along their traces on the face; the pressure is zero there and largest,
γw H/2, on the line of intersection at mid-height (H: the wedge's height, from the toe O to the
top vertex A). The pressure over each face is then a pyramid with a mean of γw H/6:
U1 = γw H A1 / 6, U2 = γw H A2 / 6.

Conventions: x east, y north, z up; SI units (m, N, Pa, N/m³); angles in degrees; a plane's
orientation is (dip, dip direction), the dip direction clockwise from north, upward normal
n = (sin δ sin α, sin δ cos α, cos δ). The toe O is at the origin: planes 1, 2 and the face pass
through it, the upper surface through the point of the line of intersection at height H.

References
----------
Hoek, E. & Bray, J.W., Rock Slope Engineering, 3rd ed., IMM London 1981, ch. 8 (wedge failure)
and appendix 2 (the comprehensive solution); VALIDATION.md V5 (their example: FS 1.7407 dry,
1.8452 with cohesion, 0.8025 with water).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rockdem.analysis._checks import AnalysisError, G, angle, non_negative, positive

GAMMA_WATER = 9.81e3  # N/m³


def plane_normal(dip: float, dip_direction: float) -> np.ndarray:
    """Upward unit normal (3,) of a plane of ``dip`` and ``dip_direction`` (degrees)."""
    d, a = math.radians(dip), math.radians(dip_direction)
    return np.array([math.sin(d) * math.sin(a), math.sin(d) * math.cos(a), math.cos(d)])


@dataclass(frozen=True)
class WedgeGeometry:
    """A tetrahedral wedge O, A, B, C (m).

    Attributes
    ----------
    vertices : (4, 3) float64
        O (toe, origin), A (top of the line of intersection), B (planes 1, face and top),
        C (planes 2, face and top).
    normals : (4, 3) float64
        Upward unit normals of plane 1, plane 2, the face and the upper surface.
    line : (3,) float64
        Unit vector along the line of intersection, pointing down (from A to O).
    height : float
        H, the height of A above O (m).
    volume : float
        m³. ``area1``, ``area2`` : faces on planes 1 and 2 (m²).
    """

    vertices: np.ndarray
    normals: np.ndarray
    line: np.ndarray
    height: float
    volume: float
    area1: float
    area2: float

    @property
    def plunge(self) -> float:
        """Plunge of the line of intersection (degrees below horizontal)."""
        return math.degrees(math.asin(-self.line[2]))

    @property
    def trend(self) -> float:
        """Trend of the line of intersection (degrees clockwise from north, down the line)."""
        return math.degrees(math.atan2(self.line[0], self.line[1])) % 360.0


@dataclass(frozen=True)
class WedgeResult:
    """Factor of safety of a wedge and the forces behind it (N).

    Attributes
    ----------
    fs : float
        Factor of safety (inf when nothing drives the wedge).
    mode : str
        ``"both planes"``, ``"plane 1"`` or ``"plane 2"`` (lift-off from the other), or
        ``"lifted"`` (both reactions negative: the wedge falls free, FS = 0).
    normal1, normal2 : float
        Total normal reactions N1, N2 (N; the one lifted off is 0).
    uplift1, uplift2 : float
        Water forces U1, U2 (N).
    driving, resisting : float
        Denominator and numerator of the FS (N).
    weight : float
        W (N).
    """

    fs: float
    mode: str
    normal1: float
    normal2: float
    uplift1: float
    uplift2: float
    driving: float
    resisting: float
    weight: float


def _corner(n_a, n_b, n_c, d_c):
    """The point on planes a, b (through the origin) and c (n_c · x = d_c)."""
    return np.linalg.solve(np.array([n_a, n_b, n_c]), np.array([0.0, 0.0, d_c]))


def wedge_geometry(plane1, plane2, face, top, height: float) -> WedgeGeometry:
    """The wedge cut by planes 1 and 2 from a slope ``face`` and upper surface ``top``.

    Parameters
    ----------
    plane1, plane2, face, top : (dip, dip_direction) in degrees
    height : float
        H (m), the height of the top of the line of intersection above the toe.

    Raises
    ------
    AnalysisError
        A plane's angles are out of range, the line of intersection does not plunge, or it
        does not daylight in the face (no wedge).
    """
    where = "wedge_geometry"
    h = positive(where, "height", height, "m")
    normals = []
    for name, plane in (("plane1", plane1), ("plane2", plane2), ("face", face), ("top", top)):
        try:
            dip, dip_direction = plane
        except (TypeError, ValueError):
            raise AnalysisError(
                f"{where}: {name} = {plane!r}; expected (dip, dip_direction) in degrees"
            ) from None
        dip = angle(where, f"{name} dip", dip, 0.0, 90.0, closed_lo=True, closed_hi=True)
        dip_direction = angle(
            where, f"{name} dip_direction", dip_direction, -360.0, 360.0, closed_hi=True
        )
        normals.append(plane_normal(dip, dip_direction))
    n1, n2, nf, nt = normals
    line = np.cross(n1, n2)
    norm = float(np.linalg.norm(line))
    if norm < 1e-9:
        raise AnalysisError(f"{where}: planes 1 and 2 are parallel; they form no wedge")
    line /= norm
    if line[2] > 0.0:
        line = -line
    if line[2] > -1e-9:
        raise AnalysisError(f"{where}: the line of intersection is horizontal; no wedge slides")
    a = line * (h / line[2])  # the top of the line: height h above O, up the line
    # The line daylights in the face when it plunges less steeply than the face in its
    # direction: the top vertex lies behind the face (n_f · A < 0, the face's upward side
    # being the air in front of the slope).
    if float(nf @ a) >= 0.0:
        raise AnalysisError(
            f"{where}: the line of intersection (plunge {math.degrees(math.asin(-line[2])):.2f}°)"
            " does not daylight in the face; no wedge can slide"
        )
    d_top = float(nt @ a)
    b = _corner(n1, nf, nt, d_top)
    c = _corner(n2, nf, nt, d_top)
    o = np.zeros(3)
    vertices = np.array([o, a, b, c])
    volume = abs(float(np.dot(a, np.cross(b, c)))) / 6.0
    area1 = 0.5 * float(np.linalg.norm(np.cross(a, b)))
    area2 = 0.5 * float(np.linalg.norm(np.cross(a, c)))
    return WedgeGeometry(vertices, np.array(normals), line, h, volume, area1, area2)


def _reactions(geometry: WedgeGeometry, weight: float) -> tuple[float, float, float]:
    """(N1, N2, W · i): the reactions that balance the weight normal to the line, and the
    weight's component down the line (N)."""
    n1, n2 = geometry.normals[0], geometry.normals[1]
    w = np.array([0.0, 0.0, -weight])
    wi = float(w @ geometry.line)
    w_perp = w - wi * geometry.line
    # n1, n2 span the plane normal to the line exactly (both are normal to it): least squares
    # is the exact 2×2 solve in that plane.
    reactions = np.linalg.lstsq(np.column_stack([n1, n2]), -w_perp, rcond=None)[0]
    return float(reactions[0]), float(reactions[1]), wi


def wedge_factor_of_safety(
    geometry: WedgeGeometry,
    unit_weight: float,
    friction1: float,
    friction2: float,
    cohesion1: float = 0.0,
    cohesion2: float = 0.0,
    water: bool = False,
    unit_weight_water: float = GAMMA_WATER,
) -> WedgeResult:
    """Hoek & Bray factor of safety of a wedge (module docstring).

    Parameters
    ----------
    geometry : WedgeGeometry
    unit_weight : float
        γ of the rock (N/m³).
    friction1, friction2 : float
        φ1, φ2 (degrees). ``cohesion1``, ``cohesion2`` : c1, c2 (Pa).
    water : bool
        Hoek & Bray's water pressures (mean γw H/6 on each plane).
    unit_weight_water : float
        γw (N/m³).
    """
    where = "wedge_factor_of_safety"
    gamma = positive(where, "unit_weight", unit_weight, "N/m³")
    tan1 = math.tan(math.radians(angle(where, "friction1", friction1, 0.0, 90.0, closed_lo=True)))
    tan2 = math.tan(math.radians(angle(where, "friction2", friction2, 0.0, 90.0, closed_lo=True)))
    c1 = non_negative(where, "cohesion1", cohesion1, "Pa")
    c2 = non_negative(where, "cohesion2", cohesion2, "Pa")
    gw = non_negative(where, "unit_weight_water", unit_weight_water, "N/m³")
    weight = gamma * geometry.volume
    u_mean = gw * geometry.height / 6.0 if water else 0.0
    u1, u2 = u_mean * geometry.area1, u_mean * geometry.area2
    big_n1, big_n2, wi = _reactions(geometry, weight)
    mode = "both planes"
    if big_n1 >= 0.0 and big_n2 >= 0.0:
        driving = wi
        resisting = (big_n1 - u1) * tan1 + (big_n2 - u2) * tan2
        resisting += c1 * geometry.area1 + c2 * geometry.area2
    else:
        w = np.array([0.0, 0.0, -weight])
        driving, resisting, mode = 0.0, 0.0, "lifted"
        for k, (tan_k, c_k, u_k, area_k) in enumerate(
            ((tan1, c1, u1, geometry.area1), (tan2, c2, u2, geometry.area2))
        ):
            n = geometry.normals[k]
            normal = -float(w @ n)
            if normal > 0.0 and (big_n1 if k == 1 else big_n2) < 0.0:
                mode = f"plane {k + 1}"
                driving = float(np.linalg.norm(w + normal * n))
                resisting = (normal - u_k) * tan_k + c_k * area_k
                big_n1, big_n2 = (normal, 0.0) if k == 0 else (0.0, normal)
                break
        if mode == "lifted":
            big_n1 = big_n2 = 0.0
    if mode == "lifted":
        fs = 0.0
    else:
        fs = math.inf if driving <= 0.0 else resisting / driving
    return WedgeResult(fs, mode, big_n1, big_n2, u1, u2, driving, resisting, weight)


def wedge_sliding_acceleration(
    geometry: WedgeGeometry, friction1: float, friction2: float, gravity: float = G
) -> float:
    """Acceleration (m/s²) of a dry, cohesionless wedge sliding down the line of intersection
    on both planes: a = g [i · (−e_z) − (N1 tan φ1 + N2 tan φ2)/W], 0 when it holds (FS ≥ 1).

    Raises
    ------
    AnalysisError
        The wedge lifts off a plane (it would not slide along the line).
    """
    where = "wedge_sliding_acceleration"
    g = positive(where, "gravity", gravity, "m/s²")
    result = wedge_factor_of_safety(geometry, 1.0, friction1, friction2)
    if result.mode != "both planes":
        raise AnalysisError(
            f"{where}: the wedge slides on {result.mode}, not along the line of intersection"
        )
    return max(0.0, g * (result.driving - result.resisting) / result.weight)


__all__ = [
    "GAMMA_WATER",
    "WedgeGeometry",
    "WedgeResult",
    "plane_normal",
    "wedge_factor_of_safety",
    "wedge_geometry",
    "wedge_sliding_acceleration",
]
