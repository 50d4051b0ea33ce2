"""The package layout: every module imports, and no module imports against the written
dependency direction (docs/architecture.md, "Layout").

A module may import modules of its own layer or of a lower one. The check reads every import
statement of every module with ``ast`` — those inside functions too, because a lazy import is
still a dependency.
"""

from __future__ import annotations

import ast
import importlib
import pkgutil
from pathlib import Path

import pytest

import rockdem

#: Layers, lowest first (docs/architecture.md). A module belongs to the layer of the longest
#: prefix listed here.
LAYERS = (
    ("rockdem.core", "rockdem._jit_cache", "rockdem._compile_notice"),
    ("rockdem.io",),
    ("rockdem.geometry", "rockdem.analysis"),
    ("rockdem.laws",),
    ("rockdem.contact",),
    ("rockdem.interactions",),
    ("rockdem.scene",),
    ("rockdem.model",),
    ("rockdem.solvers",),
    ("rockdem.runner", "rockdem.viz"),
    ("rockdem.fos",),
    ("rockdem.lab", "rockdem.ensembles", "rockdem.validate", "rockdem.cli", "rockdem"),
)

PACKAGE = Path(rockdem.__file__).resolve().parent


def layer_of(module: str) -> int:
    best, rank = -1, None
    for i, prefixes in enumerate(LAYERS):
        for p in prefixes:
            if (module == p or module.startswith(p + ".")) and len(p) > best:
                best, rank = len(p), i
    if rank is None:
        raise AssertionError(f"{module} is in no layer of LAYERS")
    return rank


def all_modules() -> list[str]:
    names = ["rockdem"]
    names += [m.name for m in pkgutil.walk_packages(rockdem.__path__, "rockdem.")]
    return sorted(names)


def module_path(name: str) -> Path:
    rel = Path(*name.split(".")[1:])
    pkg = PACKAGE / rel / "__init__.py"
    return pkg if pkg.exists() else (PACKAGE / rel).with_suffix(".py")


def imports_of(name: str) -> list[tuple[int, str]]:
    """(line, module) of every rockdem import in module ``name``."""
    tree = ast.parse(module_path(name).read_text("utf-8"))
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found += [(node.lineno, a.name) for a in node.names if a.name.startswith("rockdem")]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            if node.module.startswith("rockdem"):
                found.append((node.lineno, node.module))
    return found


@pytest.mark.parametrize("name", all_modules())
def test_every_module_imports(name):
    importlib.import_module(name)


def test_no_import_against_the_dependency_direction():
    upward = []
    for name in all_modules():
        rank = layer_of(name)
        for line, target in imports_of(name):
            if layer_of(target) > rank:
                upward.append(f"{module_path(name).relative_to(PACKAGE.parent)}:{line} {target}")
    assert not upward, "imports against the direction of docs/architecture.md:\n" + "\n".join(
        upward
    )


def _sources():
    """The package's own modules (not the validation scripts an installed rockdem carries as
    data in ``rockdem/_data``)."""
    return [p for p in sorted(PACKAGE.rglob("*.py")) if "_data" not in p.relative_to(PACKAGE).parts]


def _functions():
    """(path, node, is_kernel) of every function of the package."""
    for path in _sources():
        tree = ast.parse(path.read_text("utf-8"))
        for node in ast.walk(tree):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                kernel = any("jit" in ast.unparse(d) for d in node.decorator_list)
                yield path.relative_to(PACKAGE.parent), node, kernel


def test_modules_and_functions_stay_small():
    """Issue 11's size limits: no module over 600 lines, no Python function over 120 lines,
    no compiled kernel over 200 lines."""
    too_long = [
        f"{p}: {n} lines" for p in _sources() if (n := p.read_text("utf-8").count("\n")) > 600
    ]
    for path, node, kernel in _functions():
        length = node.end_lineno - node.lineno + 1
        if length > (200 if kernel else 120):
            too_long.append(f"{path}:{node.lineno} {node.name}: {length} lines")
    assert not too_long, "\n".join(too_long)


def test_kernels_take_at_most_15_arguments():
    many = [
        f"{path}:{node.lineno} {node.name}: {len(node.args.args)} arguments"
        for path, node, kernel in _functions()
        if kernel and len(node.args.args) + len(node.args.kwonlyargs) > 15
    ]
    assert not many, "\n".join(many)
