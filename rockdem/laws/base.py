"""The joint-law machinery: parameter schemas and the packed parameter table.

A joint law is described once, here, by a :class:`JointLaw`: its name (and aliases), an integer
``law_id`` used by the compiled contact loop to switch to its evaluator, the schema of its
parameters (units, defaults, bounds) and what it provides to the solvers (``"traction"`` for the
explicit DEM update, ``"tangent"`` for implicit solvers). Parameters of every joint in a scene are
packed into one float64 table ``(n_joints, PARAM_WIDTH)`` so that the kernels read a row by the
contact's joint index without any Python object in the loop.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from rockdem.core.errors import SceneError
from rockdem.core.layout import STATE_WIDTH  # noqa: F401  (part of the law interface)

#: Number of float64 columns of the packed parameter table (all laws share one width).
PARAM_WIDTH = 16
#: Physical range of every stiffness parameter (unit Pa/m; also bolt stiffness in N/m):
#: measured joint stiffnesses lie between ~1e8 Pa/m (soft infilled joints) and ~1e12 Pa/m
#: (fresh mated granite); the upper bound is the stiffest penalty spring one can mean, diamond's
#: Young's modulus (1.2e12 Pa) over a 0.1 mm block. Outside this range the critical time step,
#: the stresses or the spring energies run into float64 underflow / overflow (kn = 1e300 gives
#: inf energies) or the run needs 1e20 steps.
STIFFNESS_RANGE = (1.0, 1e16)
#: Upper bound of a stiffness *cap* (``kn_max``, ``ks_max``: the largest tangent stiffness a
#: nonlinear law may reach, which users set very high to mean "no cap": the Barton–Bandis
#: validation uses 1e8 × Kni = 1e18 Pa/m); far below float64 trouble for stresses and energies.
STIFFNESS_CAP = 1e20


@dataclass(frozen=True)
class Param:
    """One scalar parameter of a joint law.

    Attributes
    ----------
    name : str
        Key in the scene's ``[[joint]]`` table.
    unit : str
        SI unit as written in the docs (``"Pa/m"``, ``"Pa"``, ``"deg"``, ``"m"``, ``"-"``).
    doc : str
        One-line meaning.
    default : float or None
        ``None`` means required unless ``optional`` (then the law computes a default from the
        other parameters and sees ``None``).
    minimum, maximum : float
        Inclusive bounds unless ``exclusive_minimum`` is set.
    exclusive_minimum : bool
        Refuse ``value == minimum`` (stiffnesses must be strictly positive).
    allow_inf : bool
        Accept ``inf`` (e.g. "no limit"); otherwise values must be finite.
    choices : tuple of str
        A named option instead of a number (e.g. ``evolution = "aging"``): the value must be one
        of these strings and is stored as its index (a float, so the packed table stays float64);
        ``default`` is then the index of the default choice.
    """

    name: str
    unit: str
    doc: str
    default: float | None = None
    minimum: float = -math.inf
    maximum: float = math.inf
    exclusive_minimum: bool = False
    allow_inf: bool = False
    optional: bool = False
    choices: tuple[str, ...] = ()

    def check(self, value, where: str) -> float:
        """Return ``value`` as float or raise :class:`SceneError` naming the key."""
        if self.choices:
            if isinstance(value, str) and value in self.choices:
                return float(self.choices.index(value))
            raise SceneError(
                f"key '{self.name}' = {value!r}; expected one of "
                + ", ".join(f'"{c}"' for c in self.choices),
                where,
            )
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise SceneError(
                f"key '{self.name}' must be a number ({self.unit}), got {value!r}", where
            )
        try:
            v = float(value)
        except OverflowError:
            raise SceneError(
                f"key '{self.name}' = {str(value)[:20]}... is too large for a float", where
            ) from None
        if math.isnan(v):
            raise SceneError(f"key '{self.name}' is NaN; expected a number ({self.unit})", where)
        if math.isinf(v) and not self.allow_inf:
            raise SceneError(
                f"key '{self.name}' = {v} is not finite; expected a number ({self.unit})", where
            )
        if v < self.minimum or (self.exclusive_minimum and v <= self.minimum):
            op = ">" if self.exclusive_minimum else ">="
            raise SceneError(
                f"key '{self.name}' = {v:g} {self.unit} is out of range; expected {op} "
                f"{self.minimum:g}",
                where,
            )
        if v > self.maximum:
            raise SceneError(
                f"key '{self.name}' = {v:g} {self.unit} is out of range; expected <= "
                f"{self.maximum:g}",
                where,
            )
        lo, hi = STIFFNESS_RANGE
        if self.unit == "Pa/m" and self.maximum == math.inf and not lo <= v <= hi:
            raise SceneError(
                f"key '{self.name}' = {v!r} Pa/m is outside the physical range of stiffness "
                f"{lo:g} … {hi:g} Pa/m (joints measure 1e8 … 1e12 Pa/m; check the units)",
                where,
            )
        return v


@dataclass(frozen=True)
class JointLaw:
    """Description of a joint law.

    Attributes
    ----------
    name : str
        Canonical name used in scene files (``law = "coulomb"``).
    law_id : int
        Switch value of the compiled contact loop.
    params : tuple of Param
        Parameter schema, in the order of :meth:`pack`'s input.
    provides : frozenset of str
        ``"traction"`` (explicit update), ``"tangent"`` (implicit stiffness).
    aliases : tuple of str
        Other accepted names.
    reference : str
        Primary reference(s).
    check_fn : callable or None
        ``check_fn(values, where)`` run after every parameter passed its own check, for
        conditions between parameters (raises :class:`SceneError` naming the keys).
    refused_by : dict of str to str
        Solver methods that cannot use the law although it provides what they need, each with
        the physical reason (quoted in the build-time error).
    """

    name: str
    law_id: int
    params: tuple[Param, ...]
    provides: frozenset = field(default_factory=frozenset)
    aliases: tuple[str, ...] = ()
    reference: str = ""
    pack_fn: object = None  # callable(dict[str, float]) -> np.ndarray (PARAM_WIDTH,)
    check_fn: object = None  # callable(dict[str, float], where) -> None
    refused_by: dict = field(default_factory=dict)

    @property
    def param_names(self) -> tuple[str, ...]:
        return tuple(p.name for p in self.params)

    def validate(self, values: dict, where: str) -> dict[str, float]:
        """Check a ``[[joint]]`` table's law parameters; return them completed with defaults.

        Unknown keys are refused with the list of keys this law accepts.
        """
        known = {p.name: p for p in self.params}
        for key in values:
            if key not in known:
                raise SceneError(
                    f"unknown key '{key}' for law '{self.name}'; accepted keys: "
                    + ", ".join(sorted(known)),
                    where,
                )
        out: dict[str, float] = {}
        for p in self.params:
            if p.optional and p.name in values and values[p.name] is None:
                # None is how a validated table records an optional key that was not given:
                # validating a validated table again (dataclasses.replace) must be a no-op.
                out[p.name] = None
            elif p.name in values:
                out[p.name] = p.check(values[p.name], where)
            elif p.default is None and not p.optional:
                raise SceneError(
                    f"missing key '{p.name}' ({p.doc}, {p.unit}) required by law '{self.name}'",
                    where,
                )
            else:
                out[p.name] = None if p.default is None else float(p.default)
        if self.check_fn is not None:
            self.check_fn(out, where)
        return out

    def pack(self, values: dict[str, float]) -> np.ndarray:
        """Pack validated values into one row of the parameter table, shape (PARAM_WIDTH,)."""
        row = np.asarray(self.pack_fn(values), dtype=np.float64)
        if row.shape != (PARAM_WIDTH,):
            raise AssertionError(f"law {self.name} packed {row.shape}, expected ({PARAM_WIDTH},)")
        return row
