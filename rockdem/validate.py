"""``rockdem validate``: run the validation suite and print one table.

The suite is the set of scripts in the repository's ``validation/`` folder (each also runs on
its own: ``python validation/NAME.py [--quick]``); an installed rockdem carries a copy of them
(``rockdem/_data/validation``, made by setup.py), so the command needs no checkout.
``rockdem validate`` imports each script, calls its row builder in the quick form (``--full``:
the long form) and prints every row in one table — suite: case, expected, obtained, unit,
error, tolerance, pass (the scripts' own extra columns are left to the scripts) — followed by
the verdict. Exit code 0 when every gating row passes, 1 when a row fails or a suite raises
(the exception is reported as a failing row), 2 when the validation folder is missing or a
suite name is unknown.

Rows with ``gate = False`` (diagnostics) and info rows (no tolerance, e.g. a skipped row) are
printed but never fail the run; see validation/common.py.
"""

from __future__ import annotations

import importlib.util
import math
import sys
import time
import warnings
from collections.abc import Callable
from pathlib import Path


def find_validation_dir() -> Path:
    """The folder of the validation scripts: ``$ROCKDEM_VALIDATION_DIR`` if set, else the
    ``validation/`` folder beside the package (editable install or source checkout), else the
    copy shipped inside the installed package (``rockdem/_data/validation``, with the cases the
    scripts read in ``rockdem/_data/cases``; see setup.py). The first candidate is returned
    when none exists, for the error message."""
    import os

    package = Path(__file__).resolve().parent
    candidates = []
    if os.environ.get("ROCKDEM_VALIDATION_DIR"):
        candidates.append(Path(os.environ["ROCKDEM_VALIDATION_DIR"]))
    candidates += [package.parent / "validation", package / "_data" / "validation"]
    for folder in candidates:
        if (folder / "common.py").is_file():
            return folder.resolve()
    return candidates[0]


VALIDATION_DIR = find_validation_dir()


def _flatten(tables) -> list:
    """Rows of a script's result: a list of checks, or {title: checks}."""
    if isinstance(tables, dict):
        return [c for rows in tables.values() for c in rows]
    return list(tables)


#: name -> (script, description, call(module, full) -> rows)
SUITES: dict[str, tuple[str, str, Callable]] = {
    "limit_equilibrium": (
        "limit_equilibrium",
        "V2/V3/V4 limit-equilibrium utilities",
        lambda m, full: _flatten(m.collect(quick=not full)),
    ),
    "sliding_block": (
        "sliding_block",
        "V1 sliding block by DEM",
        lambda m, full: _flatten(m.collect(quick=not full)),
    ),
    "dda_v1": (
        "dda_v1",
        "V1 by DDA (penalty x dt table)",
        lambda m, full: _flatten(m.collect(quick=not full)),
    ),
    "dda_v3": (
        "dda_v3",
        "V3 Newmark by DDA",
        lambda m, full: m.rows(dts=(None, 1e-3, 1e-4) if full else (None,)),
    ),
    "dda_v8": (
        "dda_v8",
        "V8 the same scenes under DEM and DDA",
        lambda m, full: _flatten(m.collect(quick=not full)),
    ),
    "joint_laws": (
        "joint_laws",
        "V6 joint laws",
        lambda m, full: _flatten(m.collect(quick=not full)),
    ),
    "rbsm_elasticity": (
        "rbsm_elasticity",
        "V7 RBSM elasticity",
        lambda m, full: _flatten(m.collect(quick=not full)),
    ),
    "rbsm_brazilian": (
        "rbsm_brazilian",
        "RBSM Brazilian disc",
        lambda m, full: m.rows(quick=not full),
    ),
    "slope_stability": (
        "slope_stability",
        "V2/V4 by strength reduction, T1-T3, V3 by DEM, seismic and two-set cases",
        lambda m, full: _flatten(m.collect(quick=not full)),
    ),
}


def _load(script: str):
    path = VALIDATION_DIR / f"{script}.py"
    if str(VALIDATION_DIR) not in sys.path:
        sys.path.insert(0, str(VALIDATION_DIR))
    spec = importlib.util.spec_from_file_location(f"rockdem_validation_{script}", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


def run_suites(names, full: bool = False, echo=print) -> list:
    """Rows of the named suites, case names prefixed ``suite:``; a suite that raises gives a
    failing row naming the exception."""
    common = _load("common")
    rows = []
    for name in names:
        script, what, call = SUITES[name]
        t0 = time.perf_counter()
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                got = call(_load(script), full)
        except Exception as err:  # noqa: BLE001 - reported as a failing row
            got = [
                common.Check(
                    f"suite raised {type(err).__name__}: {err}"[:160], 0.0, math.nan, 1.0, "max"
                )
            ]
        for c in got:
            c.case = f"{name}: {c.case}"
        rows += got
        if echo is not None:
            echo(f"  {name} ({what}): {len(got)} rows, {time.perf_counter() - t0:.1f} s")
    return rows


def main(full: bool = False, only=None, list_only: bool = False) -> int:
    """The ``rockdem validate`` command; returns the exit code."""
    if list_only:
        for name, (_, what, _) in SUITES.items():
            print(f"{name:<18} {what}")
        return 0
    if not VALIDATION_DIR.is_dir():
        print(
            f"error: the validation scripts were not found (looked for {VALIDATION_DIR}, the "
            "validation/ folder beside the package and the copy shipped in it); reinstall "
            "rockdem or set ROCKDEM_VALIDATION_DIR to a checkout's validation/ folder",
            file=sys.stderr,
        )
        return 2
    names = list(only) if only else list(SUITES)
    unknown = [n for n in names if n not in SUITES]
    if unknown:
        print(
            f"error: unknown validation suite(s) {', '.join(unknown)}; known: " + ", ".join(SUITES),
            file=sys.stderr,
        )
        return 2
    form = "full" if full else "quick"
    print(f"rockdem validate ({form} form): {', '.join(names)}", flush=True)
    t0 = time.perf_counter()
    rows = run_suites(names, full=full, echo=lambda s: print(s, flush=True))
    common = _load("common")
    print()
    # One table with the common columns only: the scripts' extra columns (steps, wall time,
    # brackets, ...) differ per suite; `python validation/NAME.py` prints them.
    for c in rows:
        c.extra = {}
    common.print_table(f"validation ({form} form, {time.perf_counter() - t0:.0f} s)", rows)
    return common.print_verdict(rows, "rockdem validate")


__all__ = ["SUITES", "VALIDATION_DIR", "main", "run_suites"]
