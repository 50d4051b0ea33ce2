"""``[output]``: what a run writes (history, frames, figure, contacts), its checkpoints, and the
limits on how much it may write."""

from __future__ import annotations

from dataclasses import dataclass, field

from rockdem.core.errors import SceneError
from rockdem.io.outdir import DEFAULT_MAX_OUTPUT_GB
from rockdem.scene.checks import _none_or_table
from rockdem.scene.schema import Field, check_fields

#: Wall-clock interval of checkpoints when ``[output] checkpoint`` is not given (s).
DEFAULT_CHECKPOINT_SECONDS = 60.0
#: Most history records / VTK frames one run may write (a smaller interval is surely a typo).
MAX_HISTORY_RECORDS = 1_000_000
MAX_FRAMES = 100_000

CHECKPOINTS_FIELDS = (
    Field("every_seconds", "number", unit="s", positive=True, optional=True, doc="wall time"),
    Field("every_steps", "integer", optional=True, lo=1, expect="an integer >= 1"),
)


@dataclass
class Checkpoints:
    """``[output] checkpoint = {every_seconds = T, every_steps = N}``: write ``checkpoint.npz``
    every T s of wall time and/or every N steps (whichever comes first; at least one), and
    always at the end of the run (also when it stops unstable, with the last good state)."""

    every_seconds: float | None = None
    every_steps: int | None = None

    def __post_init__(self):
        where = "[output].checkpoint"
        check_fields(self, CHECKPOINTS_FIELDS, where)
        if self.every_seconds is None and self.every_steps is None:
            raise SceneError(
                "give 'every_seconds' (wall time, s) and/or 'every_steps', or write "
                'checkpoint = "none"',
                where,
            )


def _checkpoint(out: Output, value, where: str):
    return _none_or_table(
        value, "checkpoint", where, Checkpoints, "[output].checkpoint",
        '"none" or {every_seconds = 60} / {every_steps = 10000}', none=None,
    )  # fmt: skip


OUTPUT_FIELDS = (
    Field("max_output_gb", "number", unit="GB", positive=True, doc="largest predicted output"),
    Field("interval", "number", unit="s", positive=True, optional=True, doc="history interval"),
    Field("frame_interval", "number", unit="s", positive=True, optional=True, doc="VTK frames"),
    Field("figure", "bool", doc="write the figure"),
    Field("contacts", "bool", doc="write contact points and forces with each frame"),
    Field("checkpoint", "custom", check=_checkpoint, doc='a Checkpoints table or "none"'),
)


@dataclass
class Output:
    """``[output]``: history ``interval`` (s, default duration/100), VTK ``frame_interval`` (s,
    default the larger of interval and duration/50), ``figure`` and ``contacts`` (write contact
    points and forces with each frame), ``checkpoint`` (a :class:`Checkpoints` table, default
    every 60 s of wall time; ``"none"`` or None: no checkpoint files), ``max_output_gb``
    (largest predicted size of the outputs, GB = 1e9 bytes; a larger run is refused before it
    starts)."""

    interval: float | None = None
    frame_interval: float | None = None
    figure: bool = True
    contacts: bool = True
    checkpoint: Checkpoints | dict | str | None = field(
        default_factory=lambda: Checkpoints(every_seconds=DEFAULT_CHECKPOINT_SECONDS)
    )
    max_output_gb: float = DEFAULT_MAX_OUTPUT_GB

    def __post_init__(self):
        check_fields(self, OUTPUT_FIELDS, "[output]")


def check_output_counts(duration: float, out: Output) -> None:
    """Refuse output intervals that would write absurd numbers of records or frames."""
    interval = out.interval or duration / 100.0
    frame_interval = out.frame_interval or max(interval, duration / 50.0)
    for key, value, limit, what in (
        ("interval", interval, MAX_HISTORY_RECORDS, "history records"),
        ("frame_interval", frame_interval, MAX_FRAMES, "VTK frames"),
    ):
        if duration / value > limit:
            raise SceneError(
                f"key '{key}' = {value:g} s gives {duration / value:.3g} {what} over "
                f"[solver] duration = {duration:g} s; expected at most {limit} "
                f"(set a larger '{key}')",
                "[output]",
            )
