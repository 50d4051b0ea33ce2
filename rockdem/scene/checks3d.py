"""Value checks of the 3D scene tables (``[scene] dim = 3``): points [x, y, z], vertex lists,
face loops, convex pieces and 3-vectors.

Like :mod:`rockdem.scene.checks`, each check takes the value found, the key and the location and
returns the canonical form (tuples of floats / ints) or raises
:class:`~rockdem.core.errors.SceneError` naming the key, the value and what was expected. A
value written in 2D form ([x, y], a scalar spin) is told that the scene is 3D.

The checks here are about shape and type only; whether vertices and faces make a valid convex
polyhedron (planar faces, closed shell, outward orientation, convexity, positive volume) is
checked when the model is built (:func:`rockdem.model.build3d.build_model3d`, through
``rockdem.geometry.polyhedron``).

Units: m for coordinates, m/s and rad/s for velocities.
"""

from __future__ import annotations

from rockdem.core.errors import SceneError
from rockdem.scene.checks import _sequence, _show, _vector

#: The hint every 2D-form value in a 3D scene gets.
IN_3D = "this is a 3D scene ([scene] dim = 3)"


def _vector3(value, key: str, where: str, unit: str, names: str) -> tuple[float, float, float]:
    """A 3-vector ``names`` (e.g. ``[vx, vy, vz]``) of finite numbers, as a tuple of floats;
    a 2-vector or a scalar is refused with the 3D hint."""
    seq = _sequence(value)
    if seq is None or len(seq) != 3:
        u = f" ({unit})" if unit else ""
        raise SceneError(
            f"key '{key}' = {_show(value)}; {IN_3D}: expected a vector {names}{u}", where
        )
    return _vector(seq, key, where, 3, unit)


def _point3(value, key: str, where: str) -> tuple[float, float, float]:
    """A point [x, y, z] (m) within the coordinate range of the geometry (each |c| <= 1e9 m)."""
    from rockdem.geometry.polygon import MAX_COORDINATE

    p = _vector3(value, key, where, "m", "[x, y, z]")
    if max(abs(c) for c in p) > MAX_COORDINATE:
        raise SceneError(
            f"key '{key}' = {list(p)} is too far from the origin; expected |x|, |y|, |z| <= "
            f"{MAX_COORDINATE:g} m (check the units)",
            where,
        )
    return p


def _points3(value, key: str, where: str) -> tuple[tuple[float, float, float], ...]:
    """At least 4 distinct points [x, y, z] (m): the vertices of a polyhedron."""
    seq = _sequence(value)
    if seq is None or len(seq) < 4:
        raise SceneError(
            f"key '{key}' must be a list of at least 4 [x, y, z] points (m; the corners of a "
            f"polyhedron), got {_show(value)}",
            where,
        )
    points = tuple(_point3(p, f"{key}[{k}]", where) for k, p in enumerate(seq))
    seen: dict[tuple, int] = {}
    for k, p in enumerate(points):
        if p in seen:
            raise SceneError(
                f"key '{key}[{k}]' = {list(p)} repeats '{key}[{seen[p]}]'; expected distinct "
                "corners",
                where,
            )
        seen[p] = k
    return points


def _faces(value, key: str, where: str, n_vertices: int) -> tuple[tuple[int, ...], ...]:
    """Face loops: lists of at least 3 distinct vertex indices 0 … n_vertices − 1 (counter-
    clockwise seen from outside), at least 4 faces, every vertex used."""
    seq = _sequence(value)
    if seq is None or len(seq) < 4:
        raise SceneError(
            f"key '{key}' must be a list of at least 4 faces, each a list of vertex indices "
            f"(counter-clockwise seen from outside), got {_show(value)}",
            where,
        )
    faces = []
    for k, f in enumerate(seq):
        loop = _sequence(f)
        if (
            loop is None
            or len(loop) < 3
            or not all(type(i) is int and 0 <= i < n_vertices for i in loop)
            or len(set(loop)) != len(loop)
        ):
            raise SceneError(
                f"key '{key}[{k}]' = {_show(f)}; expected at least 3 distinct vertex indices "
                f"0 … {n_vertices - 1} (integers)",
                where,
            )
        faces.append(tuple(loop))
    unused = sorted(set(range(n_vertices)) - {i for f in faces for i in f})
    if unused:
        raise SceneError(
            f"key '{key}' uses no face for vertex {unused[0]}; every vertex must be a corner "
            "of some face",
            where,
        )
    return tuple(faces)


def _polyhedron_table(value, key: str, where: str) -> tuple:
    """One convex piece ``{vertices = [[x, y, z], ...], faces = [[i, j, k, ...], ...]}``
    (``faces`` optional: the convex hull), as ``(vertices, faces or None)``."""
    if not isinstance(value, dict):
        raise SceneError(
            f"key '{key}' = {_show(value)}; expected a table {{vertices = [[x, y, z], ...], "
            "faces = [[i, j, k, ...], ...]}} (faces optional)",
            where,
        )
    unknown = sorted(set(value) - {"vertices", "faces"})
    if unknown:
        raise SceneError(
            f"unknown key {unknown[0]!r} in '{key}'; accepted keys: vertices, faces", where
        )
    if "vertices" not in value:
        raise SceneError(f"missing required key 'vertices' in '{key}'", where)
    vertices = _points3(value["vertices"], f"{key}.vertices", where)
    faces = value.get("faces")
    if faces is not None:
        faces = _faces(faces, f"{key}.faces", where, len(vertices))
    return vertices, faces


def _pieces(value, key: str, where: str) -> tuple:
    """The convex pieces of one concave block: a non-empty list of piece tables."""
    seq = _sequence(value)
    if not seq:
        raise SceneError(
            f"key '{key}' must be a non-empty list of convex pieces {{vertices = ..., faces = "
            f"...}}, got {_show(value)}",
            where,
        )
    return tuple(
        p if isinstance(p, tuple) and len(p) == 2 else _polyhedron_table(p, f"{key}[{k}]", where)
        for k, p in enumerate(seq)
    )


def _rows4(value, key: str, where: str) -> tuple:
    """Rows [t, x, y, z] of a 3D motion table (times increasing), with the 3D hint for
    [t, x, y] rows."""
    from rockdem.scene.checks import _table_rows

    seq = _sequence(value)
    if seq:
        for k, r in enumerate(seq):
            row = _sequence(r)
            if row is not None and len(row) == 3:
                raise SceneError(
                    f"key '{key}[{k}]' = {_show(r)}; {IN_3D}: expected rows [t, x, y, z]", where
                )
    return _table_rows(value, key, where, 4, "[t, x, y, z]")
