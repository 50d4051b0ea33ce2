"""The ``rockdem ensemble`` sub-command: its arguments and its handler (rockdem.cli calls both).

rockdem ensemble SCENE --samples N [--method le | --fos | --run] [--scheduler ADDRESS]
                 [--workers W] [--seed S] [--lhs] --out DIR
"""

from __future__ import annotations

import sys

__all__ = ["add_parser", "main"]


def add_parser(sub):
    """Add the ``ensemble`` sub-parser to ``sub`` (argparse sub-parsers); returns it."""
    e = sub.add_parser("ensemble", help="probability of failure from an ensemble of realisations")
    e.add_argument("scene", help="scene file (.toml) with distributions and an [ensemble] table")
    e.add_argument("--samples", type=int, help="N members (default: [ensemble] samples)")
    kind = e.add_mutually_exclusive_group()
    kind.add_argument("--method", choices=("le", "fos", "run"), help="member job (default le)")
    kind.add_argument("--fos", dest="method", action="store_const", const="fos",
                      help="members by strength reduction (rockdem fos)")  # fmt: skip
    kind.add_argument("--run", dest="method", action="store_const", const="run",
                      help="members as ordinary runs (runout)")  # fmt: skip
    e.add_argument("--scheduler", metavar="ADDRESS", help="Dask scheduler, e.g. tcp://host:8786")
    e.add_argument("--workers", type=int, help="LocalCluster workers (default: the cores)")
    e.add_argument("--seed", type=int, help="master seed (default: [ensemble] seed, else 0)")
    e.add_argument("--lhs", action="store_true", default=None, help="Latin hypercube sampling")
    e.add_argument("--joints", nargs="+", metavar="NAME", help="fos members: joints reduced")
    e.add_argument("--out", required=True, help="output folder (a rerun resumes it)")
    e.add_argument("--overwrite", action="store_true", help="discard another ensemble's members")
    e.add_argument("--no-progress", action="store_true", help="never show a progress bar")
    e.add_argument("--quiet", action="store_true", help="print nothing on success")
    return e


def main(args) -> int:
    """Run the ensemble of ``args``; print the PoF line; return the exit code (2 on bad input,
    1 when members are missing after the run, 130 on Ctrl-C)."""
    from rockdem.core.errors import RockdemError
    from rockdem.ensembles.driver import ensemble

    try:
        r = ensemble(
            args.scene,
            args.samples,
            out=args.out,
            method=args.method,
            seed=args.seed,
            lhs=args.lhs,
            scheduler=args.scheduler,
            workers=args.workers,
            joints=args.joints,
            progress=False if args.no_progress else None,
            overwrite=args.overwrite,
        )
    except RockdemError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"interrupted: finished members are kept in {args.out}; rerun to continue",
              file=sys.stderr)  # fmt: skip
        return 130
    s = r.summary
    if not args.quiet:
        pof = "n/a" if s["pof"] is None else f"{s['pof']:.4g}"
        ci = "" if s["pof"] is None else " (95 %: {:.4g} … {:.4g})".format(*s["pof_ci95"])
        print(f"{s['scene']}: {s['method']} ensemble of {s['samples']}: PoF = {pof}{ci}; "
              f"{s['n_ok']} ok, {s['n_error']} errors, {s['n_missing']} missing")  # fmt: skip
        fs = s["fs"]
        if fs.get("n"):
            print(f"  FS mean {fs['mean']:.4g}, std {fs['std']:.4g}; reliability index "
                  f"{s.get('reliability_index', float('nan')):.3g}")  # fmt: skip
        print(f"  outputs in {r.out}/ ({r.timing['members_run']} members run, "
              f"{r.timing['members_skipped']} already finished)")  # fmt: skip
    for b, why in r.timing["batch_errors"].items():
        print(f"error: batch {b} did not run: {why} (rerun to retry)", file=sys.stderr)
    return 1 if s["n_missing"] else 0
