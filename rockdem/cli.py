"""Command line.

``rockdem run SCENE.toml [--out DIR] [--resume] [--allow-large] [--overwrite]``
``[--allow-outside-files]``
    Run a scene. Exit codes: 0 success (status completed or equilibrium), 2 input or output
    error (one line starting with ``error:`` naming the file, key or block, or the output
    folder: refused, locked, read-only, disk full), 3 the run became unstable (the message says
    what happened; outputs up to the last good state are written), 130 interrupted by Ctrl-C
    (a checkpoint is written first when the run has checkpoints; the line says how to resume).
``rockdem fos SCENE.toml [--out DIR] [--joints NAME ...] [--solver dem|dda] [--tolerance F]``
    (the options may also come before the scene: ``rockdem fos --joints plane SCENE.toml``).
    Factor of safety by strength reduction (:mod:`rockdem.fos`): prints the factor with its
    bracket and the trial table, writes ``fos.json`` and ``fos.png``. Exit 0 with a factor,
    2 input error, 4 no factor found in the search range (stable or unstable throughout).
``rockdem validate [--full] [--only NAME ...]``
    Run the validation suite (:mod:`rockdem.validate`) and print one table; exit 1 if a row
    fails.

The first command after installing or changing rockdem compiles numba's kernels (about 1-2 min
on one core); a line on stderr says so (:mod:`rockdem._compile_notice`), later runs load them
from the cache.
"""

from __future__ import annotations

import argparse
import sys
import warnings
from pathlib import Path

from rockdem.core.errors import RockdemError
from rockdem.core.methods import methods_with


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
    r.add_argument(
        "--allow-large",
        action="store_true",
        help="run even if the predicted time steps (> 1e8) or domain blocks (> 200 000) exceed "
        "the limits (rockdem.model.limits)",
    )
    r.add_argument(
        "--overwrite",
        action="store_true",
        help="accept an output folder rockdem did not write: files with rockdem's output names "
        "in it are replaced (other files are always kept)",
    )
    r.add_argument(
        "--allow-outside-files",
        action="store_true",
        help="let file paths in the scene (motion records) lead outside the scene's folder",
    )
    r.add_argument("--no-progress", action="store_true", help="never show a progress bar")
    r.add_argument("--quiet", action="store_true", help="print nothing on success")
    f = sub.add_parser("fos", help="factor of safety by strength reduction")
    # nargs="?": `--joints NAME ...` is greedy and would take a scene given after it; main()
    # takes the scene back from the end of the list (see _scene_after_joints).
    f.add_argument("scene", nargs="?", help="scene file (.toml), before or after the options")
    f.add_argument("--out", help="output folder (default: out/<scene file stem>_fos)")
    f.add_argument(
        "--joints",
        nargs="+",
        metavar="NAME",
        action="extend",
        help="[[joint]] names whose strength is reduced (default: all joints); may be repeated",
    )
    f.add_argument(
        "--solver",
        choices=methods_with("strength_reduction"),
        help="default: the scene's [solver] method",
    )
    f.add_argument(
        "--tolerance",
        type=float,
        default=0.01,
        help="final bracket width on the factor (absolute, default 0.01)",
    )
    f.add_argument("--start", type=float, default=1.0, help="first trial factor (default 1)")
    f.add_argument("--quiet", action="store_true", help="print only the factor line")
    f.add_argument(
        "--allow-outside-files",
        action="store_true",
        help="let file paths in the scene (motion records) lead outside the scene's folder",
    )
    v = sub.add_parser("validate", help="run the validation suite and print one table")
    v.add_argument("--full", action="store_true", help="the long forms (minutes to hours)")
    v.add_argument("--only", nargs="+", metavar="NAME", help="run only these suites (see --list)")
    v.add_argument("--list", action="store_true", help="list the suites and exit")
    from rockdem.ensembles.command import add_parser as add_ensemble_parser

    e = add_ensemble_parser(sub)
    # for errors after parsing
    p.subcommand_parsers = {"run": r, "fos": f, "validate": v, "ensemble": e}
    return p


def _print_summary(s: dict) -> None:
    """Print the summary of a run; every solver's own fields (RBSM has no time step bound, no
    contact overlaps and no energy residual, only the work balance of its bonds)."""
    print(
        f"{s['scene']}: {s['status']} at t = {s['time']:.6g} s after {s['steps']} steps "
        f"({s['wall_time_s']:.2f} s wall)"
    )
    line = []
    if s.get("dt") is not None:
        line.append(f"dt = {s['dt']:.3g} s")
    if s.get("dt_ratio") is not None:
        line.append(f"dt/dt_crit = {s['dt_ratio']:.3g}")
    line.append(f"blocks = {s['n_blocks']}")
    if "max_contacts" in s:
        line.append(f"max contacts = {s['max_contacts']}")
    if "n_bonds" in s and "bonds_intact" in s:
        line.append(
            f"bonds = {s['n_bonds']} ({s['bonds_intact']} intact, "
            f"{s.get('bonds_partly_broken', 0)} partly broken, {s.get('bonds_broken', 0)} broken)"
        )
    print("  " + "  ".join(line))
    if "max_overlap_to_size" in s and "max_overlap_to_length" in s:
        print(
            f"  max overlap / block size = {s['max_overlap_to_size']:.3g}  "
            f"max overlap / contact length = {s['max_overlap_to_length']:.3g}"
        )
    e = s.get("energy") or {}
    unit = "J" if s.get("dim") == 3 else "J/m"  # 2D energies are per metre of thickness
    if "residual" in e and "relative_residual" in e:
        print(
            f"  energy residual = {e['residual']:.4g} {unit} ({e['relative_residual']:.3g} of "
            "the largest term)"
        )
    elif "external_work" in e:
        print(
            f"  external work = {e['external_work']:.4g} {unit}, elastic energy = "
            f"{e.get('elastic', float('nan')):.4g} {unit}, dissipated = "
            f"{e.get('dissipated', float('nan')):.4g} {unit}"
        )
    acc = s.get("accuracy")
    if acc:
        print(f"  accuracy: {acc['verdict']}")
        for note in acc["notes"]:
            print(f"    {note}")


def _print_staged(s: dict) -> None:
    """One line per stage of a staged run (rockdem.runner.stages), then the analysis total."""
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


def _scene_after_joints(parser: argparse.ArgumentParser, args) -> None:
    """``rockdem fos --joints a b SCENE``: argparse gives SCENE to ``--joints`` (greedy
    ``nargs="+"``); take it back when no scene was given and the last name is a scene file
    (ends in .toml or is an existing file)."""
    if args.scene is None and args.joints:
        last = args.joints[-1]
        if last.lower().endswith(".toml") or Path(last).is_file():
            args.scene = args.joints.pop()
            if not args.joints:
                parser.error("argument --joints: expected at least one joint NAME before the scene")
    if args.scene is None:
        parser.error("the following arguments are required: scene")


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``rockdem`` console script; returns the exit code."""
    from rockdem._compile_notice import CompileNotice

    parser = _parser()
    args = parser.parse_args(argv)
    if args.command == "fos":
        _scene_after_joints(parser.subcommand_parsers["fos"], args)
    # The first run after installing (or changing) rockdem compiles the kernels for a minute
    # or two: say so rather than being silent.
    try:
        if getattr(args, "quiet", False):
            return _main(args)
        with CompileNotice():
            return _main(args)
    except BrokenPipeError:
        # The reader of our output went away (`rockdem validate --list | head`): not an error
        # worth a traceback. Point stdout at devnull so the interpreter's final flush is quiet.
        import os

        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 1


def _main(args) -> int:
    if args.version:
        from rockdem import __version__

        print(f"rockdem {__version__}")
        return 0
    if args.command is None:
        _parser().print_help()
        return 2
    if args.command == "fos":
        return _fos(args)
    if args.command == "ensemble":
        from rockdem.ensembles.command import main as ensemble_main

        return ensemble_main(args)
    if args.command == "validate":
        from rockdem.validate import main as validate_main

        return validate_main(full=args.full, only=args.only, list_only=args.list)
    try:
        from rockdem import load_scene
        from rockdem.runner.runner import run

        out = _out_folder(args, str(Path("out") / Path(args.scene).stem))
        scene = load_scene(args.scene, allow_outside_files=args.allow_outside_files)
        with warnings.catch_warnings():
            _show_output_warnings()
            result = run(
                scene,
                out=out,
                progress=False if args.no_progress else None,
                resume=args.resume,
                allow_large=args.allow_large,
                overwrite=args.overwrite,
            )
    except RockdemError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as exc:
        return _interrupted(args, exc)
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


#: Exit code of a run stopped by Ctrl-C (128 + SIGINT, the shell convention).
EXIT_INTERRUPTED = 130


def _out_folder(args, default: str) -> str:
    """``--out`` as given, the default when not given; an empty ``--out ""`` is an error."""
    if args.out is None:
        return default
    if not args.out.strip():
        raise RockdemError(f'{args.scene}: --out "{args.out}": expected a folder name')
    return args.out


def _show_output_warnings() -> None:
    """Inside ``catch_warnings``: hide Python warnings, but print rockdem's warnings about the
    size of the outputs as one ``warning:`` line each, before the run starts."""
    from rockdem.core.errors import OutputWarning

    warnings.simplefilter("ignore")
    warnings.simplefilter("always", OutputWarning)

    def show(message, category, *args, **kw):
        if issubclass(category, OutputWarning):
            print(f"warning: {message}", file=sys.stderr, flush=True)

    warnings.showwarning = show


def _interrupted(args, exc: KeyboardInterrupt) -> int:
    from rockdem.core.errors import RunInterrupted

    if isinstance(exc, RunInterrupted):
        print(f"error: {exc.message}", file=sys.stderr)
    elif args.command == "run":
        print(
            f"error: {args.scene}: interrupted (Ctrl-C); no checkpoint was written at the "
            "interruption (an earlier checkpoint in the output folder, if any, can be continued "
            "with --resume)",
            file=sys.stderr,
        )
    else:
        print(f"error: {args.scene}: interrupted (Ctrl-C); nothing was written", file=sys.stderr)
    return EXIT_INTERRUPTED


def _fos(args) -> int:
    from rockdem.fos import FosSettings, factor_of_safety

    def echo(t) -> None:
        if not args.quiet:
            print(
                f"  trial F = {t.factor:.4f}: {'stable' if t.stable else 'unstable'} "
                f"({t.verdict}, {t.wall_s:.1f} s)",
                flush=True,
            )

    try:
        from rockdem import load_scene
        from rockdem.fos import FosError

        out = _out_folder(args, str(Path("out") / f"{Path(args.scene).stem}_fos"))
        scene = load_scene(args.scene, allow_outside_files=args.allow_outside_files)
        try:
            settings = FosSettings(tolerance=args.tolerance, start=args.start)
        except FosError as err:
            raise FosError(f"{args.scene}: {err}") from None
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            result = factor_of_safety(
                scene, joints=args.joints, solver=args.solver, out=out, settings=settings,
                echo=echo,
            )  # fmt: skip
    except RockdemError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as exc:
        return _interrupted(args, exc)
    print(result.headline())
    if not args.quiet:
        print(result.table())
        for note in result.notes:
            print(f"  note: {note}")
        print(f"  outputs in {out}/ (fos.json, fos.png)")
    return 0 if result.factor is not None else 4


if __name__ == "__main__":
    sys.exit(main())
