"""Reading scene files (TOML) into :class:`~rockdem.scene.Scene`, strictly.

Every table and key is checked: an unknown or misspelled key is an error naming the file, the
table (and the block or joint by name) and the accepted keys — never a silent default. TOML
syntax errors are reported with the file name and tomllib's line and column.
"""

from __future__ import annotations

import os
import tomllib
from pathlib import Path

from rockdem.core.errors import SceneError
from rockdem.io.files import MAX_SCENE_BYTES, read_input_file
from rockdem.scene.blocks import Block, Domain
from rockdem.scene.checks import _from_table, with_source
from rockdem.scene.dims import screen_dimension
from rockdem.scene.joints import Joint, JointSet
from rockdem.scene.loads import Bolt, Load, Seismic, Water
from rockdem.scene.materials import Material
from rockdem.scene.mesh import Bond, Mesh
from rockdem.scene.output import Output
from rockdem.scene.scene import Scene, SceneInfo
from rockdem.scene.scene3d import Block3D, Domain3D, JointSet3D
from rockdem.scene.solver import Contact, Solver

_ARRAY_TABLES = {
    "material", "joint", "block", "jointset", "mesh", "bond", "load", "bolt", "stage",
}  # fmt: skip
_TABLES = {"scene", "domain", "contact", "solver", "output", "water", "seismic"}


def scene_from_dict(
    data: dict, source: str | None = None, *, allow_outside_files: bool = False
) -> Scene:
    """Build and validate a Scene from the parsed TOML dictionary.

    Parameters
    ----------
    data : dict
        Output of ``tomllib.load``.
    source : str, optional
        File name, prefixed to every error message. Relative file paths in the scene (a
        ``motion.record``) are relative to its folder.
    allow_outside_files : bool, default False
        Let file paths in the scene point outside the scene file's folder.
    """
    try:
        scene = _scene_from_dict(data, source, allow_outside_files)
    except SceneError as err:
        raise with_source(err, source) from None
    except RecursionError:
        # Arrays nested hundreds deep (hostile input) exhaust Python's recursion while a value
        # is checked or shown; no scene value is nested deeper than three.
        raise SceneError(
            "a value is nested too deeply (arrays in arrays ...); expected numbers, [x, y] "
            "points and lists of points",
            source,
        ) from None
    return scene.validate(recheck=False)  # its errors carry scene.source; tables just built


def _refuse_distributions(data: dict) -> None:
    """A value given as a distribution (``{dist = ...}``, rockdem.ensembles) has no single run:
    say so, naming where it is, before any table would call it "not a number"."""

    def walk(value, where):
        if isinstance(value, dict):
            if "dist" in value:
                raise SceneError(
                    f"{where} is a distribution ({value['dist']!r}); `rockdem run` needs a "
                    "number: give one, or run the scene with "
                    "`rockdem ensemble FILE --samples N --out DIR` (docs/ensembles.md)"
                )
            for k, v in value.items():
                walk(v, f"{where}.{k}")
        elif isinstance(value, list):
            for i, v in enumerate(value):
                walk(v, f"{where}[{i}]")

    for key, value in data.items():
        if isinstance(value, list):
            for i, table in enumerate(value):
                name = table.get("name") if isinstance(table, dict) else None
                label = f"[[{key}]] {name!r}:" if name else f"[[{key}]] #{i + 1}:"
                for k, v in table.items() if isinstance(table, dict) else ():
                    walk(v, f"{label} key '{k}'")
        elif isinstance(value, dict):
            for k, v in value.items():
                walk(v, f"[{key}] key '{k}'")


def _scene_from_dict(data: dict, source: str | None, allow_outside: bool = False) -> Scene:
    if not isinstance(data, dict):
        raise SceneError(f"a scene must be a table of tables, got {type(data).__name__}")
    for key, value in data.items():
        if key in _ARRAY_TABLES:
            if not isinstance(value, list) or not all(isinstance(v, dict) for v in value):
                raise SceneError(f"'{key}' must be an array of tables, written [[{key}]]")
        elif key in _TABLES:
            if not isinstance(value, dict):
                raise SceneError(f"'{key}' must be a table, written [{key}]")
        elif key == "ensemble":
            raise SceneError(
                "[ensemble] describes an ensemble of realisations; run it with "
                "`rockdem ensemble FILE --samples N --out DIR` (docs/ensembles.md)"
            )
        else:
            accepted = ", ".join(
                [f"[{t}]" for t in sorted(_TABLES)] + [f"[[{t}]]" for t in sorted(_ARRAY_TABLES)]
            )
            raise SceneError(f"unknown table or key '{key}'; accepted: {accepted}")
    _refuse_distributions(data)
    if "solver" not in data:
        raise SceneError("missing required table [solver] (method, duration)")
    # [scene] dim = 3 builds the 3D tables (rockdem.scene.scene3d); keys and tables of the
    # other dimension are refused first, by name (rockdem.scene.dims).
    info = data.get("scene", {})
    dim = info.get("dim", 2) if isinstance(info, dict) else 2
    three = type(dim) is int and dim == 3
    screen_dimension(data, three, _named)
    block_cls, domain_cls, jointset_cls = (
        (Block3D, Domain3D, JointSet3D) if three else (Block, Domain, JointSet)
    )
    materials = [
        _from_table(Material, t, _named("material", t, k))
        for k, t in enumerate(data.get("material", []))
    ]
    joints = [_joint(t, k) for k, t in enumerate(data.get("joint", []))]
    blocks = [
        _from_table(
            block_cls,
            _resolve_record(t, _named("block", t, k), source, allow_outside),
            _named("block", t, k),
        )
        for k, t in enumerate(data.get("block", []))
    ]
    jointsets = [
        _from_table(jointset_cls, t, _named("jointset", t, k))
        for k, t in enumerate(data.get("jointset", []))
    ]
    meshes = [
        _from_table(Mesh, t, _named("mesh", t, k)) for k, t in enumerate(data.get("mesh", []))
    ]
    bonds = [_from_table(Bond, t, _named("bond", t, k)) for k, t in enumerate(data.get("bond", []))]
    loads = [_from_table(Load, t, _named("load", t, k)) for k, t in enumerate(data.get("load", []))]
    return Scene(
        scene=_from_table(SceneInfo, data.get("scene", {}), "[scene]"),
        materials=materials,
        joints=joints,
        blocks=blocks,
        domain=_from_table(domain_cls, data["domain"], "[domain]") if "domain" in data else None,
        jointsets=jointsets,
        contact=_from_table(Contact, data.get("contact", {}), "[contact]"),
        solver=_from_table(Solver, data["solver"], "[solver]"),
        output=_from_table(Output, data.get("output", {}), "[output]"),
        source=source,
        meshes=meshes,
        bonds=bonds,
        loads=loads,
        water=_from_table(Water, data["water"], "[water]") if "water" in data else None,
        bolts=[
            _from_table(Bolt, t, _named("bolt", t, k)) for k, t in enumerate(data.get("bolt", []))
        ],
        seismic=_from_table(Seismic, data["seismic"], "[seismic]") if "seismic" in data else None,
        stages=_stages(data.get("stage", []), source, allow_outside),
    )


def _stages(tables: list, source: str | None, allow_outside: bool = False) -> list:
    """``[[stage]]`` tables (rockdem.scene.stages), motion records relative to the scene file."""
    if not tables:
        return []
    from rockdem.scene.stages import stage_from_table

    out = []
    for k, t in enumerate(tables):
        motion = t.get("motion")
        if isinstance(motion, dict):
            t = {
                **t,
                "motion": {
                    b: _resolve_record(
                        {"motion": m}, f"[[stage]] #{k + 1} motion '{b}'", source, allow_outside
                    )["motion"]
                    for b, m in motion.items()
                },
            }
        out.append(stage_from_table(t, k))
    return out


def _resolve_record(t: dict, where: str, source: str | None, allow_outside: bool = False) -> dict:
    """A block table whose ``motion.record`` path is resolved against the scene file's folder
    (absolute, links followed) and refused if it leads outside that folder, unless
    ``allow_outside``: a scene file received from elsewhere must not be able to read (and put
    into the outputs) any file the user can read."""
    motion = t.get("motion")
    if not (source and isinstance(motion, dict) and isinstance(motion.get("record"), str)):
        return t
    folder = Path(os.path.realpath(Path(source).parent))
    record = Path(os.path.realpath(folder / motion["record"]))
    if not allow_outside and not record.is_relative_to(folder):
        raise SceneError(
            f"key 'record' = {motion['record']!r} leads outside the scene file's folder "
            f"{str(folder)!r}; put the record next to the scene, or allow it with "
            "`rockdem run --allow-outside-files` (load_scene(..., allow_outside_files=True))",
            f"{where}.motion",
        )
    return {**t, "motion": {**motion, "record": str(record)}}


def _named(table: str, t: dict, k: int) -> str:
    """Location of the k-th table of an array: by its name when it has a printable one."""
    name = t.get("name")
    if isinstance(name, str) and name.strip() and name.isprintable():
        return f"[[{table}]] '{name}'"
    return f"[[{table}]] #{k + 1}"


def _joint(t: dict, k: int) -> Joint:
    where = _named("joint", t, k)
    for key in ("name", "law"):
        if key not in t:
            raise SceneError(f"missing required key '{key}'", where)
    params = {key: v for key, v in t.items() if key not in ("name", "law", "between")}
    return Joint(name=t["name"], law=t["law"], params=params, between=t.get("between"))


def load_scene(path, *, allow_outside_files: bool = False) -> Scene:
    """Read and validate a scene file.

    Parameters
    ----------
    path : str or Path
        A ``.toml`` scene file: a regular file of at most
        :data:`~rockdem.io.files.MAX_SCENE_BYTES`.
    allow_outside_files : bool, default False
        Let file paths in the scene (``motion.record``) lead outside the scene file's folder.

    Returns
    -------
    Scene

    Raises
    ------
    SceneError
        With the file name, the table/key and what was expected.
    """
    if not isinstance(path, str | os.PathLike) or (isinstance(path, str) and not path.strip()):
        raise SceneError(
            f"load_scene needs the path of a scene file (str or os.PathLike), got {path!r}"
        )
    path = Path(path)
    text = read_input_file(path, MAX_SCENE_BYTES, "scene file")
    try:
        data = tomllib.loads(text.decode("utf-8"))
    except UnicodeDecodeError:
        raise SceneError("scene file is not UTF-8 text", str(path)) from None
    except tomllib.TOMLDecodeError as err:
        raise SceneError(f"invalid TOML: {err}", str(path)) from None
    except RecursionError:
        raise SceneError(
            "invalid TOML: arrays or tables nested too deeply for the reader; expected numbers, "
            "[x, y] points and lists of points",
            str(path),
        ) from None
    return scene_from_dict(data, source=str(path), allow_outside_files=allow_outside_files)
