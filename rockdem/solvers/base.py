"""The solver protocol: what the runner, the staged analysis and ``rockdem fos`` ask of a solver.

Every solver class (one per ``[solver] method``, registered in :data:`rockdem.core.methods.METHODS`)
derives from :class:`Solver`. The runner drives it through this interface only and never probes
it with ``hasattr``: the optional parts have defaults here (no bonds, no own outline, no start
procedure, no checkpoints), and what a method can do is its :attr:`Solver.capabilities` entry.

Units: SI (m, s, rad, N, J); positions are relative to the model's local origin
(:func:`rockdem.model.model.local_origin`), the runner adds it back for the outputs.
"""

from __future__ import annotations

import numpy as np

from rockdem.core.methods import METHODS, Method


class Solver:
    """Base class and interface of every solver.

    Required (every solver defines them)
    ------------------------------------
    method : str
        Class attribute, the ``[solver] method`` name; it selects :attr:`capabilities`.
    model : Model
        The model the solver was built from (:class:`rockdem.model.model.Model`).
    advance(t_target, max_dt=None, *, pause_step=None, pause_wall=None) -> int
        Advance to ``t_target`` (s); returns a status of :mod:`rockdem.core.codes` (``OK``,
        ``EQUILIBRIUM``, ``PAUSED`` at a step where the state is exact, or an unstable code).
        Static solvers accept and ignore the pause arguments.
    time : float
        Current time (s). ``steps`` : int, steps taken. ``dt`` : float or None, the time step
        (s; DDA: the largest step; None for a static solver).
    pos : (n_blocks, 3) float64
        Current [x, y, θ] (m, m, rad). ``pos0`` : (n_blocks, 2), the centroids at the start.
    vmid : (n_blocks, 3) float64
        Current [vx, vy, ω] (m/s, rad/s; the explicit solvers' mid-step velocity).
    state_columns() -> dict
        Per-block history columns, ``x, y, rotation, vx, vy, omega`` first, then the solver's
        own (e.g. DDA stresses), each (n_blocks,).
    contacts() -> dict
        The contact points for the VTK contact frames (``point``, ``force``, ``normal``,
        ``gap``, ``length``, ``state``, ``normal_stress``, ``shear_stress``).
    energy() -> dict ; ledger() -> dict
        The energy balance and the accuracy ledger of the summary.
    failure_message(status) -> str
        Why an unstable status stopped the run.
    compute_seconds : float
        Wall time spent advancing (s).

    Optional (defaults here)
    ------------------------
    See :meth:`prepare_start`, :meth:`world_outline`, :meth:`bond_frame`, :meth:`bond_table`,
    :meth:`displacement_start`, :meth:`start_positions`, :meth:`checkpoint_state` /
    :meth:`restore_state` (:attr:`supports_checkpoint`), :meth:`unbalanced_ratio` (from the
    class attribute :attr:`ratio_slot`), :meth:`set_joint_params`.
    """

    method: str = ""
    #: The method's declared capabilities (:class:`rockdem.core.methods.Method`), set for every
    #: subclass from :data:`~rockdem.core.methods.METHODS` by its ``method``.
    capabilities: Method | None = None
    #: Index of the unbalanced-force ratio (largest unbalanced force / mean contact force) in
    #: the solver's ``acc`` array, the slot its compiled step writes (:meth:`unbalanced_ratio`);
    #: None: the method keeps no such ratio.
    ratio_slot: int | None = None
    #: True when the class implements both :meth:`checkpoint_state` and :meth:`restore_state`
    #: (set for every subclass; a run can then write checkpoints and resume).
    supports_checkpoint: bool = False

    def __init_subclass__(cls, **kwargs) -> None:
        super().__init_subclass__(**kwargs)
        cls.capabilities = METHODS.get(cls.method)
        cls.supports_checkpoint = (
            cls.checkpoint_state is not Solver.checkpoint_state
            and cls.restore_state is not Solver.restore_state
        )

    # ------------------------------------------------------------------ optional parts
    def prepare_start(self):
        """``[solver] start``: bring the blocks to their starting state before the first step
        (e.g. the DEM settles blocks at rest). Default: nothing (they start as placed)."""
        return None

    def world_outline(self) -> np.ndarray | None:
        """The current block outlines, (n_outline, 2) m, when the solver deforms its blocks
        (DDA); None: the rigid outlines at :attr:`pos` are drawn."""
        return None

    def bond_frame(self):
        """Line cells of the bonds for a VTK frame (``rockdem.io.vtk.write_line_frame``
        arguments), or None when the run has no bonds."""
        return None

    def bond_table(self) -> str | None:
        """``bonds.csv`` text (final state and breaking time of every bond), or None."""
        return None

    def displacement_start(self) -> np.ndarray:
        """Positions (n_blocks, 2) m the displacement outputs count from: :attr:`pos0`
        (a staged solver: the analysis start or the last stage that reset displacements)."""
        return self.pos0

    def start_positions(self) -> np.ndarray:
        """[x, y, θ] (n_blocks, 3) drawn as the figure's start outlines: :attr:`pos0` at zero
        rotation (a later stage: where the stage started)."""
        x0 = np.zeros_like(self.pos)
        x0[:, :2] = self.pos0
        return x0

    def checkpoint_state(self) -> dict:
        """The full state as named arrays and scalars (``rockdem.io.checkpoint``); a solver
        that cannot be checkpointed does not override it (:attr:`supports_checkpoint`)."""
        raise NotImplementedError(f"solver '{self.method}' has no checkpoint state")

    def restore_state(self, state) -> None:
        """Continue from a :meth:`checkpoint_state` (bit for bit)."""
        raise NotImplementedError(f"solver '{self.method}' cannot restore a checkpoint")

    # ------------------------------------------------------------------ strength reduction
    def unbalanced_ratio(self) -> float:
        """The current unbalanced-force ratio (largest unbalanced force / mean contact force,
        dimensionless), the solver's own measure of static equilibrium.

        Raises
        ------
        NotImplementedError
            The method keeps no such ratio (a static solver).
        """
        if self.ratio_slot is None:
            raise NotImplementedError(f"solver '{self.method}' keeps no unbalanced-force ratio")
        return float(self.acc[self.ratio_slot])

    def set_joint_params(self, table: np.ndarray) -> None:
        """Replace the joint parameter table the solver's steps read (the next step uses it).

        Parameters
        ----------
        table : (n_joints, PARAM_WIDTH) float64
            Packed law parameters (``JointLaw.pack``), one row per ``[[joint]]`` of the model.
        """
        self.model.set_joint_params(table)


__all__ = ["Solver"]
