"""A small explicit state-machine toolkit in the spirit of B-Human's CABSL options.

A :class:`Machine` is a named set of :class:`State` values, built once and checked at
construction (unique names, a known initial state, every transition target known).  Each
:meth:`Machine.tick` at sim time ``t_s``:

1. evaluates the current state's transitions in order, *before* any action; the first whose
   ``when`` holds is taken, its reason logged, and the new state's transitions are evaluated in
   turn (a chain of at most :data:`MAX_CHAIN` transitions per tick, so a loop is an error, not a
   hang);
2. raises :class:`NoTransitionError` if the state reached is a ``decision`` state (one that must
   be left on the tick it is entered) and none of its transitions applies;
3. runs the state's ``action``, then ticks its sub-machine, if it has one.

``state_time_s`` comes from the sim times given to :meth:`tick` -- never the wall clock -- and
time running backward is an error.  Every transition, at every nesting level, is appended to one
log shared with the sub-machines, as :class:`TransitionRecord` ``(t_s, from, to, reason)`` with
full state paths, and reported through :mod:`logging` (logger ``behaviors.machine``).

>>> m = Machine("door", [
...     State("closed", transitions=[Transition("open", lambda v: v.state_time_s >= 1.0,
...                                             "closed for a second")]),
...     State("open")], initial="closed")
>>> m.tick(0.0); m.path
'door/closed'
>>> m.tick(1.0); m.path
'door/open'
>>> m.log[-1]
TransitionRecord(t_s=1.0, from_path='door/closed', to_path='door/open', reason='closed for a second')
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field
from typing import Callable, Sequence

from ers7.errors import Ers7Error

_log = logging.getLogger("behaviors.machine")

#: Transitions one machine may take in a single tick; more means two states hand the tick back
#: and forth, which is a design error we want to hear about rather than spin on.
MAX_CHAIN = 8


class BehaviorError(Ers7Error):
    """Base of the behaviours package's errors (an ``Ers7Error``, so the CLI reports them)."""


class MachineError(BehaviorError):
    """A state machine met something its design does not allow."""


class UnknownStateError(MachineError, ValueError):
    """A state name that the machine does not have; the message lists the valid ones."""


class NoTransitionError(MachineError):
    """A decision state was entered and none of its transitions applied."""


@dataclass(frozen=True)
class TransitionRecord:
    """One logged transition: sim time (s), full state paths, and why."""

    t_s: float
    from_path: str
    to_path: str
    reason: str

    def to_dict(self) -> dict:
        return {"t_s": self.t_s, "from": self.from_path, "to": self.to_path, "reason": self.reason}


@dataclass(frozen=True)
class View:
    """What a condition or action sees of its machine on this tick (times in sim seconds)."""

    t_s: float
    state: str
    state_time_s: float
    sub_done: bool       # the state's sub-machine is in a final state (False without one)
    sub_path: str | None  # the sub-machine's current path below this state


Condition = Callable[[View], bool]
Action = Callable[[View], None]


@dataclass(frozen=True)
class Transition:
    """Go to ``target`` when ``when(view)`` holds.  ``reason`` is logged: a string, or a callable
    of the view for a reason with numbers in it (e.g. the ball distance that triggered it)."""

    target: str
    when: Condition
    reason: str | Callable[[View], str]

    def __post_init__(self) -> None:
        if not isinstance(self.target, str) or not self.target:
            raise ValueError(f"Transition.target = {self.target!r} must be a state name")
        if not callable(self.when):
            raise ValueError(f"Transition to {self.target!r}: when = {self.when!r} is not callable")
        if not (isinstance(self.reason, str) and self.reason) and not callable(self.reason):
            raise ValueError(f"Transition to {self.target!r}: reason = {self.reason!r} must be a "
                             "non-empty string or a callable")

    def reason_text(self, view: View) -> str:
        return self.reason(view) if callable(self.reason) else self.reason


@dataclass(frozen=True)
class State:
    """A state: ``on_enter`` once on entry, ``action`` every tick it is current, transitions
    checked every tick before the action.  ``final`` marks where the machine is done (its parent
    sees ``sub_done``); ``decision`` states must be left on the tick they are entered."""

    name: str
    transitions: Sequence[Transition] = ()
    action: Action | None = None
    on_enter: Action | None = None
    sub: "Machine | None" = None
    final: bool = False
    decision: bool = False

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name or "/" in self.name:
            raise ValueError(f"State.name = {self.name!r} must be a non-empty name without '/'")
        object.__setattr__(self, "transitions", tuple(self.transitions))
        if self.decision and not self.transitions:
            raise ValueError(f"decision state {self.name!r} has no transitions")


class Machine:
    """A state machine (see the module docstring).  Raises :class:`UnknownStateError` at
    construction for an unknown initial state or transition target, ``ValueError`` for
    duplicate state names."""

    def __init__(self, name: str, states: Sequence[State], initial: str) -> None:
        if not isinstance(name, str) or not name or "/" in name:
            raise ValueError(f"Machine name {name!r} must be a non-empty name without '/'")
        self.name = name
        self.states: dict[str, State] = {}
        for s in states:
            if s.name in self.states:
                raise ValueError(f"machine {name!r}: duplicate state {s.name!r}")
            self.states[s.name] = s
        if not self.states:
            raise ValueError(f"machine {name!r} has no states")
        self._check_known(initial, "initial state")
        for s in self.states.values():
            for tr in s.transitions:
                self._check_known(tr.target, f"target of a transition from {s.name!r}")
        self.initial = initial
        self.log: list[TransitionRecord] = []
        self._prefix = f"{name}/"
        for s in self.states.values():
            if s.sub is not None:
                s.sub._attach(self, s.name)
        self._current: str = initial
        self._entered_s: float | None = None  # None: not started (entered on the first tick)
        self._t_s: float | None = None

    # --- inspection -----------------------------------------------------------------------

    @property
    def state(self) -> str:
        return self._current

    @property
    def path(self) -> str:
        """Full path of the current state, nested sub-machines included: ``"acquire/approach/slow"``
        (a sub-machine is named by the state that holds it)."""
        return f"{self._prefix}{self._current}" + self._tail()

    def _tail(self) -> str:
        sub = self.states[self._current].sub
        if sub is not None and sub._entered_s is not None:
            return f"/{sub._current}" + sub._tail()
        return ""

    @property
    def done(self) -> bool:
        return self._entered_s is not None and self.states[self._current].final

    def state_time_s(self) -> float:
        """Sim seconds spent in the current state (0 before the first tick)."""
        if self._entered_s is None or self._t_s is None:
            return 0.0
        return self._t_s - self._entered_s

    def view(self) -> View:
        s = self.states[self._current]
        t = self._t_s if self._t_s is not None else 0.0
        sub = s.sub
        sub_active = sub is not None and sub._entered_s is not None
        return View(t, self._current, self.state_time_s(), bool(sub_active and sub.done),
                    sub.path[len(sub._prefix):] if sub_active else None)

    # --- running --------------------------------------------------------------------------

    def reset(self) -> None:
        """Back to the initial state, entered anew on the next tick (sub-machines too)."""
        self._current = self.initial
        self._entered_s = None
        for s in self.states.values():
            if s.sub is not None:
                s.sub.reset()

    def goto(self, target: str, t_s: float, reason: str) -> None:
        """Force a transition from outside (a supervisor): logged like any other.  Raises
        :class:`UnknownStateError` for a state this machine does not have."""
        self._check_known(target, "goto target")
        self._advance_clock(t_s)
        if self._entered_s is None:
            self._entered_s = t_s
        self._switch(target, reason)

    def tick(self, t_s: float) -> None:
        """One frame at sim time ``t_s`` (transitions, then actions; see the module docstring)."""
        self._advance_clock(t_s)
        if self._entered_s is None:
            self._enter(self._current)
        chain = 0
        while True:
            s = self.states[self._current]
            view = self.view()
            taken = next((tr for tr in s.transitions if tr.when(view)), None)
            if taken is None:
                if s.decision:
                    raise NoTransitionError(
                        f"{self.path}: decision state with no applicable transition at "
                        f"t = {t_s:.3f} s (checked {[tr.target for tr in s.transitions]})")
                break
            chain += 1
            if chain > MAX_CHAIN:
                tail = ", ".join(f"{r.from_path}->{r.to_path}" for r in self.log[-MAX_CHAIN:])
                raise MachineError(f"{self._prefix}{self._current}: more than {MAX_CHAIN} transitions "
                                   f"in one tick at t = {t_s:.3f} s (a loop?): {tail}")
            self._switch(taken.target, taken.reason_text(view))
        # no transition since ``view`` was taken (conditions only read it): the action sees it too
        if s.action is not None:
            s.action(view)
        if s.sub is not None:
            s.sub.tick(t_s)

    # --- internals ------------------------------------------------------------------------

    def _attach(self, parent: "Machine", state_name: str) -> None:
        """Become the sub-machine of ``parent``'s state: share its log, prefix paths with it."""
        self.log = parent.log
        self._prefix = f"{parent._prefix}{state_name}/"
        for s in self.states.values():
            if s.sub is not None:
                s.sub._attach(self, s.name)

    def _check_known(self, name: str, what: str) -> None:
        if name not in self.states:
            raise UnknownStateError(f"machine {self.name!r}: {what} {name!r} is not a state; "
                                    f"valid: {', '.join(self.states)}")

    def _advance_clock(self, t_s: float) -> None:
        if isinstance(t_s, bool) or not isinstance(t_s, (int, float)) or not math.isfinite(t_s):
            raise ValueError(f"machine {self.name!r}: sim time {t_s!r} must be a finite number")
        if self._t_s is not None and t_s < self._t_s:
            raise ValueError(f"machine {self.name!r}: sim time ran backward: {t_s} s after {self._t_s} s")
        self._t_s = float(t_s)

    def _switch(self, target: str, reason: str) -> None:
        before = self.path
        old = self.states[self._current]
        if old.sub is not None:
            old.sub.reset()
        self._current = target
        self._enter(target)
        rec = TransitionRecord(self._t_s, before, self.path, reason)
        self.log.append(rec)
        _log.info("%.3f s %s -> %s: %s", rec.t_s, rec.from_path, rec.to_path, reason)

    def _enter(self, name: str) -> None:
        self._entered_s = self._t_s
        s = self.states[name]
        if s.sub is not None:
            s.sub.reset()
        if s.on_enter is not None:
            s.on_enter(self.view())
