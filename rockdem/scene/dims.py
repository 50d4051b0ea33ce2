"""One dimension per scene: the keys, tables and methods of 2D and 3D scenes kept apart.

``[scene] dim`` (2 or 3) decides which tables a scene holds: :class:`~rockdem.scene.Block`,
:class:`~rockdem.scene.Domain` and :class:`~rockdem.scene.JointSet` in 2D, their siblings
:class:`~rockdem.scene.scene3d.Block3D`, :class:`~rockdem.scene.scene3d.Domain3D` and
:class:`~rockdem.scene.scene3d.JointSet3D` in 3D. A key or table of the other dimension is
refused with one message naming the table, the key, its value and what the scene's dimension
expects (instead of a bare "unknown key"): :func:`screen_dimension` for a scene file (before
its tables are built), :func:`validate_dimension` for a :class:`~rockdem.scene.Scene` (also
built in Python).
"""

from __future__ import annotations

from rockdem.core.errors import SceneError
from rockdem.core.methods import METHODS
from rockdem.scene.checks import _sequence, _show

#: Keys of 2D tables that a 3D scene does not have, with what it takes instead.
KEYS_2D_ONLY = {
    "jointset": {
        "angle": "a 3D [[jointset]] is oriented by 'dip' and 'dip_direction' (deg)",
        "trace_length": "a finite 3D joint is a disc of radius 'extent' (m)",
        "gap": "a finite 3D joint is a disc of radius 'extent' (m)",
        "trace_offset": "a finite 3D joint is a disc of radius 'extent' (m)",
        "angle_scatter": "3D joint sets are regular (no orientation scatter yet)",
    },
}

#: Keys of 3D tables that a 2D scene does not have, with what it takes instead.
KEYS_3D_ONLY = {
    "block": {
        "faces": "a 2D block is the polygon of its 'vertices' [[x, y], ...]",
        "pieces": "a concave 2D block is given by its outline 'vertices' (split automatically)",
    },
    "jointset": {
        "dip": "a 2D [[jointset]] is oriented by 'angle' (deg, counter-clockwise from +x)",
        "dip_direction": "a 2D [[jointset]] is oriented by 'angle' (deg, counter-clockwise "
        "from +x)",
        "extent": "finite 2D joints are given by 'trace_length' and 'gap' (m)",
    },
}

#: Tables only 2D scenes have so far (3D: blocks, domain, joint sets, DEM only).
TABLES_2D_ONLY = ("mesh", "bond", "load", "water", "bolt", "seismic", "stage")
#: Scene attribute holding each of those tables.
_SCENE_ATTR = {
    "mesh": "meshes", "bond": "bonds", "load": "loads", "water": "water", "bolt": "bolts",
    "seismic": "seismic", "stage": "stages",
}  # fmt: skip


def _written(table: str) -> str:
    return f"[{table}]" if table in ("water", "seismic") else f"[[{table}]]"


def _refuse_2d_table(table: str) -> SceneError:
    return SceneError(
        f"{_written(table)} is not available in 3D scenes yet ([scene] dim = 3 runs blocks, a "
        "[domain] cut by [[jointset]] planes, fixed and driven blocks with the DEM); remove it "
        "or set dim = 2",
        _written(table),
    )


#: What a 2D table's value in 3D form is told, after the 2D message (unchanged).
NEEDS_3D = "[x, y, z] needs [scene] dim = 3 (a 3D scene)"


def _screen_2d_table(table: str, t: dict, where: str) -> None:
    """Values written in 3D form in a table of a 2D scene: the message the 2D check gives
    (which tests and users match), followed by the hint that the value is 3D."""
    vertices = _sequence(t.get("vertices")) if table in ("block", "domain") else None
    for k, p in enumerate(vertices or ()):
        seq = _sequence(p)
        if seq is not None and len(seq) == 3:
            raise SceneError(
                f"key 'vertices[{k}]' must be a list of 2 numbers (m), got {_show(p)}; {NEEDS_3D}",
                where,
            )
    vectors = {"block": ("velocity", "m/s"), "jointset": ("origin", "m")}.get(table)
    if vectors is not None:
        key, unit = vectors
        seq = _sequence(t.get(key))
        if seq is not None and len(seq) == 3:
            raise SceneError(
                f"key '{key}' must be a list of 2 numbers ({unit}), got {_show(t[key])}; "
                f"{NEEDS_3D}",
                where,
            )
    if table == "block" and _sequence(t.get("omega")) is not None:
        raise SceneError(
            f"key 'omega' must be a number (rad/s), got {_show(t['omega'])}; a spin vector "
            "[ωx, ωy, ωz] needs [scene] dim = 3 (a 3D scene)",
            where,
        )


def screen_dimension(data: dict, three: bool, named) -> None:
    """Refuse the keys and tables of the other dimension in a parsed scene file.

    Parameters
    ----------
    data : dict
        The parsed TOML (tables not built yet).
    three : bool
        The file's ``[scene] dim`` is 3.
    named : callable
        ``named(table, t, k)``: the location of the k-th table ``t`` of array ``table``.
    """
    if three:
        for table in TABLES_2D_ONLY:
            if table in data:
                raise _refuse_2d_table(table)
    other = KEYS_2D_ONLY if three else KEYS_3D_ONLY
    here, there = ("3D", "2D") if three else ("2D", "3D")
    for table in ("block", "jointset", "domain"):
        value = data.get(table)
        tables = [value] if isinstance(value, dict) else value
        if not isinstance(tables, list):
            continue
        for k, t in enumerate(tables):
            if not isinstance(t, dict):
                continue
            where = "[domain]" if table == "domain" else named(table, t, k)
            for key, instead in other.get(table, {}).items():
                if key in t:
                    raise SceneError(
                        f"key '{key}' = {_show(t[key])} is a {there} key and this is a {here} "
                        f"scene ([scene] dim = {3 if three else 2}): {instead}",
                        where,
                    )
            if not three:
                _screen_2d_table(table, t, where)


def _classes(dim: int):
    from rockdem.scene.blocks import Block, Domain
    from rockdem.scene.joints import JointSet
    from rockdem.scene.scene3d import Block3D, Domain3D, JointSet3D

    if dim == 3:
        return {"blocks": Block3D, "domain": Domain3D, "jointsets": JointSet3D}
    return {"blocks": Block, "domain": Domain, "jointsets": JointSet}


def _table_where(attr: str, t) -> str:
    if attr == "domain":
        return "[domain]"
    name = getattr(t, "name", None) or getattr(t, "joint", "")
    return f"[[{attr[:-1]}]] '{name}'"


def validate_dimension(scene) -> None:
    """The scene's tables and method fit its ``[scene] dim``.

    Raises
    ------
    SceneError
        A table of the other dimension (a 2D :class:`Block` in a 3D scene ...), a table 3D
        scenes do not have yet, or a method that does not run the scene's dimension.
    """
    dim = scene.scene.dim
    expected = _classes(dim)
    for attr, cls in expected.items():
        value = getattr(scene, attr)
        for t in value if isinstance(value, list | tuple) else [value]:
            if t is not None and not isinstance(t, cls):
                raise SceneError(
                    f"{type(t).__name__} table in a {dim}D scene ([scene] dim = {dim}); "
                    f"expected a {cls.__name__}",
                    _table_where(attr, t),
                )
    if dim == 3:
        for table in TABLES_2D_ONLY:
            if getattr(scene, _SCENE_ATTR[table]):
                raise _refuse_2d_table(table)
    method = METHODS.get(scene.solver.method)
    if method is not None and dim not in method.dims:
        able = [f"'{m.name}'" for m in METHODS.values() if dim in m.dims]
        raise SceneError(
            f"key 'method' = '{method.name}' does not run {dim}D scenes ([scene] dim = {dim}); "
            f"methods that run {dim}D scenes: {', '.join(able) if able else 'none yet'}",
            "[solver]",
        )
