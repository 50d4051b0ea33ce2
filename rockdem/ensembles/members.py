"""The ensemble's folder: one result file per finished batch of members, members.csv.

Layout of ``OUT``::

    ensemble_spec.json     what was asked (scene dictionary, method, N, seed, ...) and its hash
    members/batch_NNNNNN.json   results of members [NNNNNN·B, (NNNNNN+1)·B), written atomically
                           (rockdem.io.atomic) when the batch finishes on a worker
    members.csv            every member: index, inputs, status, FS, runout, failed, reason
    ensemble.json          the gathered result (rockdem.ensembles.gather)
    timing.json            wall times, workers, members per minute (varies run to run)

A batch file either exists complete or not at all, so a killed ensemble loses only the batches
in flight, and a rerun with the same spec hash runs only the batches without a file. members.csv
is rebuilt from the batch files in member order with Python's shortest round-trip float repr:
it is the same bytes whatever the number of workers, the order batches finished in, or how
many reruns it took. Wall times stay in the batch files and timing.json, out of it.
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
from pathlib import Path

from rockdem.ensembles.distributions import EnsembleError
from rockdem.io.atomic import atomic_write_text

__all__ = ["EnsembleFolder", "spec_hash"]

RESULT_FIELDS = ("status", "fs", "runout", "failed", "reason")


def spec_hash(spec: dict) -> str:
    """SHA-256 of the canonical JSON of ``spec`` (sorted keys)."""
    return hashlib.sha256(json.dumps(spec, sort_keys=True).encode()).hexdigest()


def _cell(v) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return "1" if v else "0"
    if isinstance(v, float):
        return repr(v)
    return str(v)


class EnsembleFolder:
    """The output folder of one ensemble (module docstring).

    Parameters
    ----------
    path : str or Path
    spec : dict
        JSON-able description of the ensemble; a folder holding another spec's results is
        refused unless ``overwrite`` (then its batch files are removed).
    """

    def __init__(self, path, spec: dict, overwrite: bool = False):
        self.path = Path(path)
        self.batches = self.path / "members"
        self.hash = spec_hash(spec)
        spec_file = self.path / "ensemble_spec.json"
        if spec_file.exists():
            old = json.loads(spec_file.read_text("utf-8")).get("hash")
            if old != self.hash and not overwrite:
                raise EnsembleError(
                    f"{self.path}: holds an ensemble of another scene, method, N or seed "
                    f"(spec hash {str(old)[:12]} vs {self.hash[:12]}); choose another --out or "
                    "pass --overwrite to discard its members"
                )
            if old != self.hash:
                for f in self.batches.glob("batch_*.json"):
                    f.unlink()
        self.batches.mkdir(parents=True, exist_ok=True)
        atomic_write_text(
            spec_file, json.dumps({"hash": self.hash, "spec": spec}, sort_keys=True, indent=1)
        )

    def batch_file(self, b: int) -> Path:
        return self.batches / f"batch_{b:06d}.json"

    def done(self, n_batches: int) -> set[int]:
        """Indices of the batches whose result file exists."""
        return {b for b in range(n_batches) if self.batch_file(b).exists()}

    def write_batch(self, b: int, records: list[dict]) -> None:
        """Store one finished batch atomically."""
        atomic_write_text(self.batch_file(b), json.dumps(records, allow_nan=True))

    def records(self, n_batches: int) -> list[dict]:
        """All stored member records, in member order."""
        out = []
        for b in sorted(self.done(n_batches)):
            out += json.loads(self.batch_file(b).read_text("utf-8"))
        return sorted(out, key=lambda r: r["member"])

    def write_members_csv(self, names: list[str], inputs, records: list[dict]) -> Path:
        """members.csv: one row per stored member; ``inputs`` (N, len(names)) all members'."""
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(["member", *names, *RESULT_FIELDS])
        for r in records:
            row = [float(x) for x in inputs[r["member"]]]
            w.writerow([r["member"], *map(_cell, row), *(_cell(r[f]) for f in RESULT_FIELDS)])
        target = self.path / "members.csv"
        atomic_write_text(target, buf.getvalue())
        return target

    def write_json(self, name: str, data: dict) -> Path:
        target = self.path / name
        atomic_write_text(target, json.dumps(data, sort_keys=True, indent=1, allow_nan=True) + "\n")
        return target
