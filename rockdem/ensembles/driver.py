"""``rockdem ensemble``: draw N realisations of a scene, run them on Dask, gather the result.

The scene file is read to a dictionary; its ``[ensemble]`` table (optional) holds the
ensemble's own settings and is removed before a member's scene reaches the ordinary scene
parser (:func:`rockdem.scene.scene_from_dict`)::

    [ensemble]
    samples = 1000          # N (--samples overrides)
    seed = 1                # master seed (--seed)
    method = "le"           # "le", "fos" or "run" (--method, --fos, --run)
    lhs = false             # Latin hypercube (--lhs)
    joints = ["plane"]      # fos: the joints reduced
    tolerance = 0.02        # fos: bracket width on F
    runout_limit = 0.5      # run: a member fails when its runout exceeds this (m)
    batch = 1000            # members per Dask task (default 1000 for le, 1 otherwise)
    le = { analysis = "planar", friction_angle = "joint.plane.friction", ... }
    [[ensemble.uncertain]]  # a distribution by key path instead of inline
    key = "joint.plane.cohesion"
    dist = "lognormal"
    mean = 48e3
    std = 12e3
    [[ensemble.correlation]]
    keys = ["joint.plane.cohesion", "joint.plane.friction"]
    rho = -0.5

The ``le`` table's values may themselves be distributions (an input the DEM scene has no key
for, e.g. a water depth); they are addressed as ``ensemble.le.<key>``.
"""

from __future__ import annotations

import copy
import json
import math
import os
import sys
import time
import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from rockdem.core.version import __version__
from rockdem.ensembles.distributions import EnsembleError
from rockdem.ensembles.gather import gather
from rockdem.ensembles.jobs import METHODS, run_members
from rockdem.ensembles.members import EnsembleFolder
from rockdem.ensembles.sampling import Sampler
from rockdem.io.files import read_input_file

__all__ = ["EnsembleResult", "ensemble", "read_ensemble_scene"]

_SETTINGS = (
    "samples", "seed", "method", "lhs", "joints", "tolerance", "runout_limit", "batch", "le",
    "uncertain", "correlation",
)  # fmt: skip


@dataclass
class EnsembleResult:
    """What :func:`ensemble` returns.

    Attributes
    ----------
    summary : dict
        ensemble.json's content (PoF, FS distribution, sensitivity, ...).
    names : list of str
        Input key paths. ``inputs`` : (N, len(names)) float64, every member's inputs.
    records : list of dict
        Member results in member order (status, fs, runout, failed, reason, wall_s).
    timing : dict
        Wall time, workers, members per minute of this invocation.
    out : Path
    """

    summary: dict
    names: list
    inputs: np.ndarray
    records: list
    timing: dict
    out: Path

    @property
    def pof(self):
        return self.summary["pof"]


def read_ensemble_scene(path) -> tuple[dict, dict]:
    """(scene dictionary without ``[ensemble]``, the ``[ensemble]`` table) of a scene file."""
    from rockdem.core.errors import SceneError
    from rockdem.scene.toml import MAX_SCENE_BYTES

    text = read_input_file(path, MAX_SCENE_BYTES, "scene file")
    try:
        data = tomllib.loads(text.decode("utf-8"))
    except (UnicodeDecodeError, tomllib.TOMLDecodeError) as err:
        raise SceneError(f"invalid TOML: {err}", str(path)) from None
    table = data.pop("ensemble", {})
    if not isinstance(table, dict):
        raise EnsembleError(f"{path}: 'ensemble' must be a table, written [ensemble]")
    unknown = sorted(set(table) - set(_SETTINGS))
    if unknown:
        raise EnsembleError(f"{path}: [ensemble]: unknown keys {unknown}; accepted: {_SETTINGS}")
    return data, table


def _settings(table: dict, given: dict) -> dict:
    """The [ensemble] table overridden by the arguments that were given (not None)."""
    s = {k: table.get(k) for k in _SETTINGS}
    s.update({k: v for k, v in given.items() if v is not None})
    s["method"] = s["method"] or "le"
    if s["method"] not in METHODS:
        raise EnsembleError(f"method = {s['method']!r}; expected one of {', '.join(METHODS)}")
    n = s["samples"]
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise EnsembleError(f"samples = {n!r}; expected an integer >= 1 (--samples N)")
    seed = 0 if s["seed"] is None else s["seed"]
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise EnsembleError(f"seed = {seed!r}; expected an integer >= 0")
    s["seed"] = seed
    if s["method"] == "le" and not isinstance(s["le"], dict):
        raise EnsembleError("method 'le' needs an [ensemble.le] table (analysis = ..., inputs)")
    batch = s["batch"] or (1000 if s["method"] == "le" else 1)
    if isinstance(batch, bool) or not isinstance(batch, int) or batch < 1:
        raise EnsembleError(f"batch = {batch!r}; expected an integer >= 1")
    s["batch"] = batch
    return s


def ensemble(
    scene,
    samples: int | None = None,
    *,
    out,
    method: str | None = None,
    seed: int | None = None,
    lhs: bool | None = None,
    scheduler: str | None = None,
    workers: int | None = None,
    joints=None,
    tolerance: float | None = None,
    runout_limit: float | None = None,
    batch: int | None = None,
    progress: bool | None = None,
    overwrite: bool = False,
    figures: bool = True,
    client=None,
) -> EnsembleResult:
    """Run an ensemble of realisations of ``scene`` (module docstring) and gather it.

    Parameters
    ----------
    scene : str or Path
        Scene file with distributions (and optionally an ``[ensemble]`` table).
    samples : int
        N. Other settings: module docstring (arguments override the ``[ensemble]`` table).
    out : str or Path
        Output folder (rockdem.ensembles.members). A rerun into it runs only the unfinished
        members of the same spec.
    scheduler : str, optional
        Address of a running Dask scheduler (``tcp://host:8786``); default a LocalCluster of
        ``workers`` processes (default: the cores).
    client : dask.distributed.Client, optional
        Use this client (tests, notebooks) instead of opening one.

    Returns
    -------
    EnsembleResult
    """
    data, table = read_ensemble_scene(scene)
    given = dict(samples=samples, method=method, seed=seed, lhs=lhs, joints=joints)
    given.update(tolerance=tolerance, runout_limit=runout_limit, batch=batch)
    s = _settings(table, given)
    template = copy.deepcopy(data)
    if s["le"] is not None:
        template["ensemble"] = {"le": s["le"]}
    sampler = Sampler.from_scene(
        template, s["uncertain"] or (), s["correlation"] or (), s["seed"], bool(s["lhs"])
    )
    if not sampler.inputs:
        raise EnsembleError(f"{scene}: no distribution in the scene; nothing is uncertain")
    n, nb = s["samples"], math.ceil(s["samples"] / s["batch"])
    job = {k: s[k] for k in ("method", "joints", "tolerance", "runout_limit")}
    job.update(le=sampler.template.get("ensemble", {}).get("le"), source=str(scene))
    spec = {"version": __version__, "scene": data, "settings": s}
    folder = EnsembleFolder(out, json.loads(json.dumps(spec)), overwrite=overwrite)
    inputs = sampler.sample(np.arange(n), n)
    t0 = time.perf_counter()
    todo = sorted(set(range(nb)) - folder.done(nb))
    info = {"workers": None, "scheduler": scheduler or "LocalCluster", "batch_errors": {}}
    if todo:
        _compute(folder, sampler, job, inputs, s["batch"], todo, info, progress, client, scheduler,
                 workers)  # fmt: skip
    wall = time.perf_counter() - t0
    records = folder.records(nb)
    summary = gather(sampler.names, inputs, records, n)
    summary.update(
        scene=str(scene), method=s["method"], samples=n, seed=s["seed"], lhs=bool(s["lhs"]),
        batch=s["batch"], inputs={d.where: {"dist": d.kind, **d.params} for d in sampler.inputs},
        rockdem_version=__version__,
    )  # fmt: skip
    folder.write_members_csv(sampler.names, inputs, records)
    folder.write_json("ensemble.json", summary)
    ran = sum(min(s["batch"], n - b * s["batch"]) for b in todo)
    timing = {**info, "wall_s": wall, "members_run": ran, "members_skipped": n - ran}
    timing["members_per_minute"] = 60.0 * ran / wall if ran and wall > 0 else None
    folder.write_json("timing.json", timing)
    if figures and records:
        from rockdem.ensembles.figures import plot_ensemble

        plot_ensemble(summary, sampler.names, inputs, records, folder.path)
    return EnsembleResult(summary, sampler.names, inputs, records, timing, folder.path)


def _show_progress(progress: bool | None) -> bool:
    if progress is not None:
        return progress
    return sys.stderr.isatty() and not os.environ.get("CI")


def _compute(folder, sampler, job, inputs, bsize, todo, info, progress, client, scheduler, workers):
    """Submit the unfinished batches and store each one as it finishes."""
    from dask.distributed import as_completed
    from tqdm import tqdm

    from rockdem.ensembles.cluster import dask_client

    n = len(inputs)

    def submit(c):
        info["workers"] = len(c.scheduler_info()["workers"])
        sampler_f = c.scatter(sampler, broadcast=True)
        futures = {}
        for b in todo:
            members = np.arange(b * bsize, min(n, (b + 1) * bsize))
            f = c.submit(
                run_members, sampler_f, job, members, inputs[members], pure=False,
                key=f"rockdem-ensemble-{folder.hash[:10]}-{b}",
            )  # fmt: skip
            futures[f] = b
        total = sum(min(bsize, n - b * bsize) for b in todo)
        with tqdm(total=total, unit="member", disable=not _show_progress(progress)) as bar:
            try:
                for f in as_completed(futures):
                    if f.status != "finished":
                        # The task itself failed (a worker died, a member outside run_members'
                        # guard): no file, so a rerun retries it; the members count as missing.
                        err = f.exception()
                        info["batch_errors"][str(futures[f])] = f"{type(err).__name__}: {err}"
                        continue
                    records = f.result()
                    folder.write_batch(futures[f], records)
                    bar.update(len(records))
            except BaseException:
                c.cancel(list(futures))  # a kill loses only the members in flight
                raise

    if client is not None:
        submit(client)
        return
    with dask_client(scheduler, workers) as c:
        submit(c)
