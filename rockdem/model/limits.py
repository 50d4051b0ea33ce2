"""Size limits checked before a run starts: a scene that would need an absurd number of time
steps or of blocks is refused at once, with the cause, instead of running silently for days or
ending in an out-of-memory crash.

- :data:`MAX_STEPS`: ``duration / Δt``. A joint stiffness of 1e30 Pa/m or a density of 1e-12
  kg/m³ gives a Δt of picoseconds, i.e. 1e12 steps for a 2 s run.
- :data:`MAX_BLOCKS`: the number of blocks the ``[[jointset]]`` lines would cut the
  ``[domain]`` into, predicted before cutting (several closely spaced sets can give millions
  of blocks: gigabytes, then an allocation failure inside the geometry library).

Both are refused with a :class:`~rockdem.core.errors.SceneError` naming the keys that set the
figure. ``rockdem run --allow-large`` (``rockdem.run(..., allow_large=True)``) runs such a scene
anyway.
"""

from __future__ import annotations

import math

from rockdem.core.errors import SceneError
from rockdem.core.methods import METHODS

#: Largest predicted step count (duration / Δt) run without ``allow_large``. A 40-block DEM
#: model steps at about 5 µs: 1e8 steps is ten minutes there, hours on a large model.
MAX_STEPS = 1e8

#: Largest predicted block count of a jointed ``[domain]`` run without ``allow_large``.
MAX_BLOCKS = 200_000

_OVERRIDE = "rockdem run --allow-large (Python: rockdem.run(..., allow_large=True))"


def predicted_blocks(scene) -> float:
    """Blocks the scene's ``[[jointset]]`` lines would cut its ``[domain]`` into (0 without a
    domain), an upper estimate computed before any cutting.

    Lines of one set with spacing s cut the domain (area A, diameter D) into at most D/s + 1
    strips; two sets at an angle Δθ add one block per crossing, and crossings of two families
    of lines with total lengths L_i = A/s_i and L_j = A/s_j occur at the density
    L_i L_j |sin Δθ| / A² per unit area (uniform lines). So

        n ≈ 1 + Σ_i D/s_i + Σ_{i<j} (A/s_i)(A/s_j)|sin(θ_i − θ_j)| / A.

    A set with a single line (no spacing) counts as total length D. Non-persistent traces
    (``trace_length``, ``gap``) scale a set's length by trace/(trace + gap). Scatter is ignored.
    """
    if scene.domain is None or not scene.jointsets:
        return 0.0
    if scene.scene.dim == 3:
        from rockdem.model.build3d import predicted_blocks3d

        return predicted_blocks3d(scene)
    from shapely.geometry import Polygon

    poly = Polygon(scene.domain.vertices)
    area = float(poly.area)
    x0, y0, x1, y1 = poly.bounds
    diameter = math.hypot(x1 - x0, y1 - y0)
    if not (area > 0.0 and math.isfinite(area) and diameter > 0.0):
        return 0.0
    sets = []  # (angle rad, lines count, total line length in the domain)
    for s in scene.jointsets:
        fraction = 1.0
        if s.trace_length is not None:
            fraction = s.trace_length / (s.trace_length + max(s.gap or 0.0, 0.0))
        if s.spacing is None or not s.spacing > 0.0:
            sets.append((math.radians(s.angle), 1.0, diameter * fraction))
        else:
            sets.append((math.radians(s.angle), diameter / s.spacing, area / s.spacing * fraction))
    n = 1.0 + sum(k for _, k, _ in sets)
    for i in range(len(sets)):
        for j in range(i + 1, len(sets)):
            n += sets[i][2] * sets[j][2] * abs(math.sin(sets[i][0] - sets[j][0])) / area
    return n


def check_blocks(scene, allow_large: bool = False) -> None:
    """Refuse a domain predicted to be cut into more than :data:`MAX_BLOCKS` blocks.

    Raises
    ------
    SceneError
        Naming the joint sets and their spacings, the prediction and the override.
    """
    n = predicted_blocks(scene)
    if allow_large or n <= MAX_BLOCKS:
        return
    sets = ", ".join(
        f"'{s.name or s.joint}' spacing = {s.spacing:g} m"
        if s.spacing
        else f"'{s.name or s.joint}'"
        for s in scene.jointsets
    )
    raise SceneError(
        f"the joint sets ({sets}) would cut the domain into about {n:.3g} blocks, more than "
        f"the limit of {MAX_BLOCKS:,} (memory and run time grow with the block count); "
        f"increase the spacings or reduce the domain, or run anyway with {_OVERRIDE}",
        "[[jointset]]",
    )


def check_steps(duration: float, dt: float | None, method: str, allow_large: bool = False):
    """Refuse a run predicted to need more than :data:`MAX_STEPS` time steps.

    Parameters
    ----------
    duration : float
        ``[solver] duration``, s.
    dt : float or None
        The solver's time step (DEM) or largest step (DDA), s; None for a static solver.
    method : str
        ``[solver] method``, named in the message.

    Raises
    ------
    SceneError
        Naming duration, Δt, the predicted count, what sets Δt and the override.
    """
    if dt is None or allow_large or not (dt > 0.0):
        return
    n = duration / dt
    if n <= MAX_STEPS:
        return
    cause = (
        "the explicit step is bounded by 2·sqrt(m/k) of the lightest block and stiffest "
        "contact: check the materials' density and the joints' kn/ks (and [solver] dt)"
        if method in METHODS and METHODS[method].explicit
        else "check [solver] dt and the materials' density and stiffness"
    )
    raise SceneError(
        f"duration {duration:g} s at dt = {dt:.3g} s needs about {n:.3g} time steps, more than "
        f"the limit of {MAX_STEPS:.0e}; {cause}; or run anyway with {_OVERRIDE}",
        "[solver] duration",
    )


__all__ = ["MAX_BLOCKS", "MAX_STEPS", "check_blocks", "check_steps", "predicted_blocks"]
