"""Command line: ``rockdem run SCENE.toml [--out DIR] [--resume]``.

Exit codes: 0 success (status completed or equilibrium), 2 input error (one line starting with
``error:`` naming the file, key or block), 3 the run became unstable (the message says what
happened; outputs up to the last good state are written).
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
        _print_summary(s)
        print(f"  outputs in {out}/")
    return 0


if __name__ == "__main__":
    sys.exit(main())
