"""What each solver method can do, declared once as data.

Every layer may read this table (it imports nothing): the scene checks a file's tables against
it, the model picks the law interface, the factor-of-safety search and the CLI list the methods
that can run it, the runner asks it instead of comparing method names. The solver class of a
method is imported lazily from ``solver_class`` (``"package.module:Class"``) by
:func:`rockdem.solvers.solver_class`, so reading a capability never imports a solver.

Adding a solver: write its sub-package under ``rockdem/solvers/`` (a class implementing
:class:`rockdem.solvers.base.Solver`) and add one :class:`Method` line to :data:`METHODS`.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Method:
    """The declared capabilities of one ``[solver] method``.

    Attributes
    ----------
    name : str
        The ``[solver] method`` value.
    solver_class : str
        ``"module:Class"`` of the solver (imported only when a run needs it).
    explicit : bool
        Explicit time stepping whose Δt is bounded by the stiffest contact (the run-size limit
        explains a huge step count by the stiffness).
    static : bool
        A static solver (no time history; ``[solver] duration`` is not a physical time).
    law_interface : str or None
        What the solver asks of a joint law: ``"traction"`` (explicit update), ``"tangent"``
        (implicit tangent stiffness), ``None`` (the solver has its own springs: RBSM).
    needs_joints : bool
        A scene with blocks must declare at least one joint law.
    slope_loads : bool
        Applies the configuration-dependent slope loads ``[water]`` and ``[[bolt]]``.
    bonds : bool
        Runs ``[[bond]]`` faces (bonded cells that break into contacts).
    face_loads : bool
        Applies ``[[load]]`` tables (prescribed face loads of the static RBSM).
    stages : bool
        Runs a staged analysis (``[[stage]]`` tables).
    strength_reduction : bool
        Can run the strength-reduction factor of safety (``rockdem fos``).
    solver_class_3d : str or None
        ``"module:Class"`` of the method's solver for 3D scenes (``[scene] dim = 3``); None:
        the method runs 2D scenes only.
    """

    name: str
    solver_class: str
    explicit: bool
    static: bool
    law_interface: str | None
    needs_joints: bool
    slope_loads: bool
    bonds: bool
    face_loads: bool
    stages: bool
    strength_reduction: bool
    solver_class_3d: str | None = None

    @property
    def dims(self) -> tuple[int, ...]:
        """The spatial dimensions the method runs: (2,) or (2, 3)."""
        return (2,) if self.solver_class_3d is None else (2, 3)


#: Every solver method, by ``[solver] method`` name (the order is the order of the docs).
METHODS: dict[str, Method] = {
    m.name: m
    for m in (
        Method(
            "dem",
            "rockdem.solvers.dem.driver:DemSolver",
            explicit=True,
            static=False,
            law_interface="traction",
            needs_joints=True,
            slope_loads=True,
            bonds=True,
            face_loads=False,
            stages=True,
            strength_reduction=True,
            solver_class_3d="rockdem.solvers.dem3d.driver:Dem3dSolver",
        ),
        Method(
            "rbsm",
            "rockdem.solvers.rbsm.driver:RbsmSolver",
            explicit=False,
            static=True,
            law_interface=None,
            needs_joints=False,
            slope_loads=False,
            bonds=True,
            face_loads=True,
            stages=False,
            strength_reduction=False,
        ),
        Method(
            "dda",
            "rockdem.solvers.dda.driver:DdaSolver",
            explicit=False,
            static=False,
            law_interface="tangent",
            needs_joints=True,
            slope_loads=True,
            bonds=True,
            face_loads=False,
            stages=False,
            strength_reduction=True,
        ),
    )
}


def methods_with(capability: str) -> tuple[str, ...]:
    """Names of the methods whose ``capability`` flag is true, in :data:`METHODS` order."""
    return tuple(name for name, m in METHODS.items() if getattr(m, capability))
