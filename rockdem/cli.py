"""Command line.

``rockdem run SCENE.toml [--out DIR] [--resume]``
    Run a scene. Exit codes: 0 success (status completed or equilibrium), 2 input error (one
    line starting with ``error:`` naming the file, key or block), 3 the run became unstable
    (the message says what happened; outputs up to the last good state are written).
``rockdem fos SCENE.toml [--out DIR] [--joints NAME ...] [--solver dem|dda] [--tolerance F]``
    Factor of safety by strength reduction (:mod:`rockdem.fos`): prints the factor with its
    bracket and the trial table, writes ``fos.json`` and ``fos.png``. Exit 0 with a factor,
    2 input error, 4 no factor found in the search range (stable or unstable throughout).
``rockdem validate [--full] [--only NAME ...]``
    Run the validation suite (:mod:`rockdem.validate`) and print one table; exit 1 if a row
    fails.
"""

from __future__ import annotations

import argparse
import sys
import warnings
from pathlib import Path

from rockdem.errors import RockdemError


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="rockdem", description="Block-based rock mechanics.")
    p.add_argument("--version", action="store_true", help="print the version and exit")
    sub = p.add_subparsers(dest="command")
    r = sub.add_parser("run", help="run a scene file")
    r.add_argument("scene", help="scene file (.toml)")
    r.add_argument("--out", help="output folder (default: out/<scene file stem>)")
    r.add_argument(
        "--resume",
        action="store_true",
        help="continue from the checkpoint in the output folder (same scene and version); "
        "without it, a previous run's outputs in the folder are replaced",
    )
    r.add_argument("--no-progress", action="store_true", help="never show a progress bar")
    r.add_argument("--quiet", action="store_true", help="print nothing on success")
    f = sub.add_parser("fos", help="factor of safety by strength reduction")
    f.add_argument("scene", help="scene file (.toml)")
    f.add_argument("--out", help="output folder (default: out/<scene file stem>_fos)")
    f.add_argument(
        "--joints",
        nargs="+",
        metavar="NAME",
        help="[[joint]] names whose strength is reduced (default: all joints)",
    )
    f.add_argument("--solver", choices=("dem", "dda"), help="default: the scene's [solver] method")
    f.add_argument(
        "--tolerance",
        type=float,
        default=0.01,
        help="final bracket width on the factor (absolute, default 0.01)",
    )
    f.add_argument("--start", type=float, default=1.0, help="first trial factor (default 1)")
    f.add_argument("--quiet", action="store_true", help="print only the factor line")
    v = sub.add_parser("validate", help="run the validation suite and print one table")
    v.add_argument("--full", action="store_true", help="the long forms (minutes to hours)")
    v.add_argument("--only", nargs="+", metavar="NAME", help="run only these suites (see --list)")
    v.add_argument("--list", action="store_true", help="list the suites and exit")
    return p


def _print_summary(s: dict) -> None:
    e = s["energy"]
    print(
        f"{s['scene']}: {s['status']} at t = {s['time']:.6g} s after {s['steps']} steps "
        f"({s['wall_time_s']:.2f} s wall)\n"
        f"  dt = {s['dt']:.3g} s  dt/dt_crit = {s['dt_ratio']:.3g}  blocks = {s['n_blocks']}  "
        f"max contacts = {s['max_contacts']}\n"
        f"  max overlap / block size = {s['max_overlap_to_size']:.3g}  "
        f"max overlap / contact length = {s['max_overlap_to_length']:.3g}\n"
        f"  energy residual = {e['residual']:.4g} J/m ({e['relative_residual']:.3g} of the "
        f"largest term)"
    )
    acc = s.get("accuracy")
    if acc:
        print(f"  accuracy: {acc['verdict']}")
        for note in acc["notes"]:
            print(f"    {note}")


def _print_staged(s: dict) -> None:
    """One line per stage of a staged run (rockdem.stages), then the analysis total."""
    print(
        f"{s['scene']}: {s['status']}: {s['stages_run']} of {s['n_stages']} stages, "
        f"t = {s['time']:.6g} s in all, {s['steps']} steps ({s['wall_time_s']:.2f} s wall)"
    )
    for r in s["stages"]:
        eq = r.get("equilibrium_reached")
        what = {True: "equilibrium", False: "NOT at equilibrium"}.get(eq, r["status"])
        if r["status"] == "unstable":
            what = "unstable"
        removed = f", removed {len(r['removed'])} blocks" if r["removed"] else ""
        print(
            f"  stage {r['index']} '{r['name']}' ({r['solve']}): {what} at t = {r['time']:.6g} s, "
            f"{r['steps']} steps, unbalanced ratio {r['unbalanced_ratio']:.3g}{removed}; "
            f"accuracy: {r['accuracy']} -> {r['folder']}/"
        )


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``rockdem`` console script; returns the exit code."""
    args = _parser().parse_args(argv)
    if args.version:
        from rockdem import __version__

        print(f"rockdem {__version__}")
        return 0
    if args.command is None:
        _parser().print_help()
        return 2
    if args.command == "fos":
        return _fos(args)
    if args.command == "validate":
        from rockdem.validate import main as validate_main

        return validate_main(full=args.full, only=args.only, list_only=args.list)
    try:
        from rockdem import load_scene
        from rockdem.runner import run

        scene = load_scene(args.scene)
        out = args.out or str(Path("out") / Path(args.scene).stem)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            result = run(
                scene,
                out=out,
                progress=False if args.no_progress else None,
                resume=args.resume,
            )
    except RockdemError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    s = result.summary
    for w in s.get("warnings", []):
        print(f"warning: {w}", file=sys.stderr)
    if s["status"] == "unstable":
        print(
            f"error: {args.scene}: run unstable: {s['message']} (outputs up to the last good "
            f"state are in {out})",
            file=sys.stderr,
        )
        return 3
    if not args.quiet:
        (_print_staged if s.get("staged") else _print_summary)(s)
        print(f"  outputs in {out}/")
    return 0


def _fos(args) -> int:
    from rockdem.fos import FosSettings, factor_of_safety

    def echo(t) -> None:
        if not args.quiet:
            print(
                f"  trial F = {t.factor:.4f}: {'stable' if t.stable else 'unstable'} "
                f"({t.verdict}, {t.wall_s:.1f} s)",
                flush=True,
            )

    out = args.out or str(Path("out") / f"{Path(args.scene).stem}_fos")
    try:
        from rockdem import load_scene

        scene = load_scene(args.scene)
        settings = FosSettings(tolerance=args.tolerance, start=args.start)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            result = factor_of_safety(
                scene, joints=args.joints, solver=args.solver, out=out, settings=settings,
                echo=echo,
            )  # fmt: skip
    except RockdemError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    print(result.headline())
    if not args.quiet:
        print(result.table())
        for note in result.notes:
            print(f"  note: {note}")
        print(f"  outputs in {out}/ (fos.json, fos.png)")
    return 0 if result.factor is not None else 4


if __name__ == "__main__":
    sys.exit(main())
