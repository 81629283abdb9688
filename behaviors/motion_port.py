"""The behaviours' one door to the motion engine: requests forwarded only when they change.

Behaviours restate what they want every tick (declarative, like CABSL actions), but the engine
restarts a script on every :class:`~runtime.motion.Capture` or :class:`~runtime.motion.Kick` it is
handed, so a repeated request must not reach it.  The port remembers the last leg and head
request it forwarded; a kick clears both, because the engine replaces them with its own
(stand, hold the last head pose) when the kick ends.  It also keeps the requests for tests and
the report.

>>> from runtime.motion import GaitParams, MotionEngine, Walk
>>> port = MotionPort(MotionEngine(GaitParams.kohl_stone_initial()))
>>> port.legs(Walk()); port.legs(Walk()); port.forwarded
1
"""

from __future__ import annotations

from runtime.motion import (Capture, HeadPosture, Kick, MotionEngine, Stand, TurnInPlace,
                            Walk)


class MotionPort:
    """Forwards changed requests to ``engine``; see the module docstring."""

    def __init__(self, engine: MotionEngine) -> None:
        self.engine = engine
        self.leg_request: Stand | Walk | TurnInPlace | None = None
        self.head_request: HeadPosture | Capture | None = None
        self.last_kick: Kick | None = None
        self.kicks = 0
        self.forwarded = 0

    def legs(self, req: Stand | Walk | TurnInPlace) -> None:
        if not isinstance(req, (Stand, Walk, TurnInPlace)):
            raise ValueError(f"not a leg request: {req!r}")
        if req != self.leg_request:
            self.leg_request = req
            self.engine.request(req)
            self.forwarded += 1

    def head(self, req: HeadPosture | Capture) -> None:
        if not isinstance(req, (HeadPosture, Capture)):
            raise ValueError(f"not a head request: {req!r}")
        if req != self.head_request:
            self.head_request = req
            self.engine.request(req)
            self.forwarded += 1

    def kick(self, req: Kick) -> None:
        """Start a kick (always forwarded: call it once, from a state's ``on_enter``)."""
        if not isinstance(req, Kick):
            raise ValueError(f"not a kick: {req!r}")
        self.engine.request(req)
        self.last_kick = req
        self.kicks += 1
        self.forwarded += 1
        self.leg_request = self.head_request = None

    @property
    def kick_active(self) -> bool:
        return self.engine.status.kick_active

    @property
    def head_settled(self) -> bool:
        return self.engine.status.head_settled
