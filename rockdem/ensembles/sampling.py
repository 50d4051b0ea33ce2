"""Uncertain inputs of a scene dictionary and their samples, member by member.

Key paths
---------
A value of a scene is named by a dotted path: the table, then for an array of tables
(``[[joint]]``, ``[[block]]``, ...) the entry's ``name`` (or its 0-based index), then the key,
then deeper keys or list indices: ``joint.plane.friction``, ``water.level``,
``block.wedge.vertices.2.1``, ``solver.damping.factor``.

Seeds
-----
Member k draws its uniforms from ``numpy.random.SeedSequence(seed, spawn_key=(0, k))`` — the
child a ``SeedSequence(seed).spawn`` would give at index k, named directly so that member k's
inputs depend on the master seed and k only: not on N, on the order members run in, or on
which worker runs them. With ``lhs=True`` (Latin hypercube) input j of member k is
(π_j(k) + v_kj) / N, v_kj from member k's stream and π_j a permutation of 0 … N−1 drawn from
``SeedSequence(seed, spawn_key=(1, j))``: stratified in every input, reproducible, but by
construction a function of N.

Correlation
-----------
``[[ensemble.correlation]] keys = [A, B], rho = ρ`` correlates two scalar inputs through a
Gaussian copula: the uniforms are mapped to normal scores z = Φ⁻¹(u), mixed by the Cholesky
factor L of the correlation matrix (z' = L z), and mapped back, u' = Φ(z'). ρ is the
correlation of the normal scores (for normal inputs, Pearson's; Spearman's ρ_s = 6/π
asin(ρ/2)). Latin hypercube and correlation together keep the margins but loosen the strata.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

import numpy as np
from scipy import special

from rockdem.ensembles.distributions import EnsembleError, parse_distribution

__all__ = [
    "Sampler",
    "find_distributions",
    "get_path",
    "member_uniforms",
    "set_path",
]


def _step(node, part: str, path: str):
    """The child of ``node`` named ``part`` (a key, an entry name or an index)."""
    if isinstance(node, dict):
        if part in node:
            return node[part]
        raise EnsembleError(f"key path '{path}': no key '{part}' (keys: {', '.join(node)})")
    if isinstance(node, list):
        for entry in node:
            if isinstance(entry, dict) and entry.get("name") == part:
                return entry
        if part.lstrip("-").isdigit() and -len(node) <= int(part) < len(node):
            return node[int(part)]
        names = [e.get("name") for e in node if isinstance(e, dict) and "name" in e]
        raise EnsembleError(
            f"key path '{path}': no entry '{part}'"
            + (f" (names: {', '.join(map(str, names))})" if names else f" ({len(node)} entries)")
        )
    raise EnsembleError(f"key path '{path}': '{part}' is below a value, not a table or list")


def get_path(data: dict, path: str):
    """The value at key path ``path`` of ``data`` (module docstring)."""
    node = data
    for part in path.split("."):
        node = _step(node, part, path)
    return node


def set_path(data: dict, path: str, value) -> None:
    """Replace the value at ``path`` in place (the key must exist)."""
    *head, last = path.split(".")
    parent = get_path(data, ".".join(head)) if head else data
    get_path(data, path)  # the key exists (a clear message if not)
    if isinstance(parent, dict):
        parent[last] = value
    else:
        idx = next(
            (i for i, e in enumerate(parent) if isinstance(e, dict) and e.get("name") == last),
            None,
        )
        parent[int(last) if idx is None else idx] = value


def find_distributions(data, prefix: str = "") -> tuple[list[tuple[str, dict]], list[tuple]]:
    """The inline distribution tables ``{dist = ...}`` and ties ``{ref = "path"}`` of a scene
    dictionary, as ([(path, table)], [(path, referenced path)]) in document order."""
    dists, refs = [], []
    items = (
        data.items()
        if isinstance(data, dict)
        else ((e.get("name", i) if isinstance(e, dict) else i, e) for i, e in enumerate(data))
    )
    for key, value in items:
        path = f"{prefix}.{key}" if prefix else str(key)
        if isinstance(value, dict) and "dist" in value:
            dists.append((path, value))
        elif isinstance(value, dict) and set(value) == {"ref"}:
            refs.append((path, value["ref"]))
        elif isinstance(value, dict | list):
            d, r = find_distributions(value, path)
            dists += d
            refs += r
    return dists, refs


def member_uniforms(seed: int, member: int, width: int) -> np.ndarray:
    """Member ``member``'s ``width`` uniforms in (0, 1) from master ``seed`` (module docstring)."""
    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(0, member)))
    # random() is in [0, 1); 0 maps to −inf under Φ⁻¹ and the unbounded quantiles.
    return np.clip(rng.random(width), 1e-300, None)


@dataclass
class Sampler:
    """Samples of the uncertain inputs of one scene dictionary.

    Attributes
    ----------
    template : dict
        The scene dictionary with distribution tables (and ``{ref}`` ties) in it.
    inputs : list of Distribution
        One per uncertain value, ``Distribution.where`` its key path, document order.
    refs : list of (path, referenced path)
    seed : int
    lhs : bool
    correlation : (n_scalar, n_scalar) float64
        Normal-score correlation of the scalar inputs (identity unless given).
    """

    template: dict
    inputs: list
    refs: list
    seed: int
    lhs: bool = False
    correlation: np.ndarray | None = None

    @classmethod
    def from_scene(cls, data: dict, uncertain=(), correlation=(), seed: int = 0, lhs=False):
        """Collect the inputs of scene dictionary ``data``: inline tables plus
        ``uncertain`` = [{key = path, dist = ..., ...}] (``[[ensemble.uncertain]]``), and the
        ``correlation`` = [{keys = [A, B], rho = ρ}] entries."""
        data = copy.deepcopy(data)
        for k, t in enumerate(uncertain):
            if not isinstance(t, dict) or "key" not in t:
                raise EnsembleError(f"[[ensemble.uncertain]] #{k + 1}: needs key = 'path'")
            get_path(data, t["key"])
            set_path(data, t["key"], {k2: v for k2, v in t.items() if k2 != "key"})
        found, refs = find_distributions(data)
        inputs = [parse_distribution(t, p) for p, t in found]
        for path, target in refs:
            if target not in [d.where for d in inputs]:
                raise EnsembleError(f"{path}: ref = '{target}' names no uncertain input")
        scalar = [d.where for d in inputs if d.scalar]
        corr = np.eye(len(scalar))
        for k, t in enumerate(correlation):
            where = f"[[ensemble.correlation]] #{k + 1}"
            keys, rho = t.get("keys"), t.get("rho")
            if not (isinstance(keys, list) and len(keys) == 2 and all(x in scalar for x in keys)):
                raise EnsembleError(f"{where}: keys must name two scalar inputs of {scalar}")
            if isinstance(rho, bool) or not isinstance(rho, int | float) or not -1 < rho < 1:
                raise EnsembleError(f"{where}: rho = {rho!r}; expected -1 < rho < 1")
            i, j = scalar.index(keys[0]), scalar.index(keys[1])
            corr[i, j] = corr[j, i] = float(rho)
        try:
            np.linalg.cholesky(corr)
        except np.linalg.LinAlgError:
            raise EnsembleError("[[ensemble.correlation]]: not positive definite") from None
        return cls(data, inputs, refs, int(seed), bool(lhs), corr)

    @property
    def names(self) -> list[str]:
        """Column names of the inputs (key paths; a Fisher ``both`` gives two)."""
        out = []
        for d in self.inputs:
            both = d.kind == "fisher" and d.params.get("give") == "both"
            out += [f"{d.where}.dip", f"{d.where}.dip_direction"] if both else [d.where]
        return out

    def uniforms(self, members: np.ndarray, n_total: int) -> np.ndarray:
        """(len(members), width) uniforms of the given members (stratified if ``lhs``)."""
        width = sum(d.n_uniforms for d in self.inputs)
        u = np.array([member_uniforms(self.seed, int(k), width) for k in members])
        u = u.reshape(len(members), width)
        if self.lhs:
            for j in range(width):
                rng = np.random.default_rng(np.random.SeedSequence(self.seed, spawn_key=(1, j)))
                perm = rng.permutation(n_total)
                u[:, j] = (perm[members] + u[:, j]) / n_total
        return u

    def sample(self, members, n_total: int) -> np.ndarray:
        """Input values (len(members), len(names)) of the given members."""
        members = np.asarray(members, dtype=np.int64)
        u = self.uniforms(members, n_total)
        cols, offsets, o = [], [], 0
        for d in self.inputs:
            offsets.append(o)
            o += d.n_uniforms
        scalar_cols = [offsets[i] for i, d in enumerate(self.inputs) if d.scalar]
        if len(scalar_cols) > 1 and not np.allclose(self.correlation, np.eye(len(scalar_cols))):
            z = special.ndtri(u[:, scalar_cols]) @ np.linalg.cholesky(self.correlation).T
            u[:, scalar_cols] = special.ndtr(z)
        for d, off in zip(self.inputs, offsets, strict=True):
            v = d.values(u[:, off : off + d.n_uniforms])
            cols.append(v if v.ndim == 2 else v[:, None])
        return np.hstack(cols) if cols else np.zeros((len(members), 0))

    def member_values(self, row: np.ndarray) -> dict:
        """{key path: value} of one member's inputs ``row`` and of the ``{ref}`` ties."""
        values, c = {}, 0
        for d in self.inputs:
            both = d.kind == "fisher" and d.params.get("give") == "both"
            values[d.where] = [float(row[c]), float(row[c + 1])] if both else float(row[c])
            c += 2 if both else 1
        for path, target in self.refs:
            values[path] = values[target]
        return values

    def member_scene(self, row: np.ndarray) -> dict:
        """The plain scene dictionary of one member (its input values, ``row``, substituted)."""
        data = copy.deepcopy(self.template)
        for path, v in self.member_values(row).items():
            set_path(data, path, v)
        return data
