"""What the lab reads of every robot controller, beside what the link drives.

:class:`runtime.link.Controller` is what the link calls each tick.  A :class:`RobotController`
also declares the perception loop it sees with -- the lab hands its ``on_frame_ready`` to the
link and reports its counts -- and what it is doing now, for the video's caption.  A controller
that sees gets its perception inside the percept source passed to its constructor; a blind one
declares ``perception = None``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol

from runtime.link import Controller

if TYPE_CHECKING:
    from runtime.perception import Perception


class RobotController(Controller, Protocol):
    """A :class:`~runtime.link.Controller` the lab can wire and report on (module docstring)."""

    perception: Perception | None  # None: a blind robot, no camera frames to feed
    state_path: str                # e.g. "supervise/acquire/approach/slow", or "walk"

    def report_dict(self) -> dict: ...
