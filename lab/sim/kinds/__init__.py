"""Scenario kinds: one module per kind, found by name in a registry.

A kind supplies everything a scenario of it needs beyond the common tables: its settings type
(one frozen dataclass, holding one frozen type per TOML table it reads), how those tables are
read and written, the world-side driver, the robot-side controller, the gait the robot starts in,
ground truth's labeller of its outcomes, and a one-line headline of its report.  The built-in
kinds are named below by import path and imported when first asked for, as python-can's
``BACKENDS`` are; a kind from elsewhere is one module that calls :func:`register_kind` (the
recipe is in ``docs/scenarios.md``).  There is no ``if kind ==`` anywhere else.

>>> get_kind("walk").world_decides_end, get_kind("acquire").needs_camera
(True, True)
>>> get_kind("swim")
Traceback (most recent call last):
...
ers7.errors.ConfigError: scenario.kind = 'swim': must be one of: posture, walk, acquire, gait-trial, steer-walk, stable-gait
"""

from __future__ import annotations

import importlib
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

from ers7.errors import ConfigError
from ers7.validation import Table, Where, check_text

if TYPE_CHECKING:
    import numpy as np

    from runtime.controller import RobotController
    from runtime.motion import GaitParams

__all__ = ["ScenarioKind", "register_kind", "get_kind", "kind_names", "BUILTIN_KINDS"]

#: the built-in kinds: name -> "module:attribute" of the kind, imported on first use
BUILTIN_KINDS = {
    "posture": "lab.sim.kinds.posture:KIND",
    "walk": "lab.sim.kinds.walk:KIND",
    "acquire": "lab.sim.kinds.acquire:KIND",
    "gait-trial": "lab.sim.kinds.gait_trial:KIND",
    "steer-walk": "lab.sim.kinds.steer_walk:KIND",
    "stable-gait": "lab.sim.kinds.stable_gait:KIND",
}
_REGISTRY: dict[str, ScenarioKind] = {}


class ScenarioKind:
    """The base of every scenario kind; a kind sets the class attributes and fills the hooks.

    ``tables``: the TOML tables the kind reads, with their key specs (unknown keys are refused);
    ``needs_field`` / ``needs_camera``: what ``[world]`` must hold; ``world_decides_end``: the run's
    end is the world side's (a driver counting traversals) rather than the runtime's;
    ``takes_gait``: ``--gait`` applies.
    """

    name: str = ""
    settings_type: type = type(None)
    tables: Mapping[str, Table] = {}
    needs_field: bool = False
    needs_camera: bool = False
    world_decides_end: bool = False
    takes_gait: bool = True

    # --- the TOML edge -------------------------------------------------------------------------

    def read(self, data: Mapping[str, Any], where: Where) -> Any:
        """The kind's settings from a scenario file's tables (already checked against
        :attr:`tables`); raises ``ConfigError`` naming the file, table, key and value."""
        raise NotImplementedError

    def to_tables(self, settings: Any) -> dict[str, Any]:
        """``settings`` as TOML-ready tables that :meth:`read` reads back to equal settings."""
        raise NotImplementedError

    # --- checks ----------------------------------------------------------------------------------

    def check(self, scenario) -> None:
        """What depends on the kind's settings and the common tables together (no files read)."""

    def check_files(self, scenario) -> None:
        """What a scenario file names must load: by default its gait."""
        self.gait(scenario, None)

    # --- the run ---------------------------------------------------------------------------------

    def gait(self, scenario, override) -> GaitParams | None:
        """The gait the robot walks (``override``, from ``--gait``, before the scenario's), or None
        for a kind that does not walk."""
        return None

    def driver(self, scenario, world, rng: np.random.Generator):
        """The world side's driver (the experimenter) on a field world."""
        from fieldsim.drivers import WorldDriver

        return WorldDriver()

    def controller(self, scenario, gait, *, ring, seed: int, truth) -> RobotController:
        """The robot side: ``ring`` the camera's frames (None without a camera), ``seed`` the
        run's, ``truth`` ground truth's labeller from :meth:`truth` (recorded, never decided by)."""
        raise NotImplementedError

    def truth(self, world):
        """Ground truth's verdict on a finished trial, ``label(trial_index, robot_outcome)``, or None."""
        return None

    def complete_report(self, report: dict, driver, scenario) -> None:
        """Add to a finished run's ``report`` what needs the robot's figures and the world's
        ``driver`` together (ground truth beside the robot's own measure), or the ``scenario``'s
        settings (a score made of the robot's figures); by default nothing."""

    def work(self, scenario) -> tuple[int, str, str] | None:
        """What a progress bar counts for this scenario: (how many, the unit's name, the key of
        the controller's report that counts them done), e.g. (12, "trial", "trials"); None: the
        run's work is its robot time (the bar then shows it against the time limit)."""
        return None

    def headline(self, report: Mapping[str, Any]) -> str:
        """One line that says how the run went, for a reader of ``ers7 run``'s output."""
        return f"{self.name}: {'finished' if report.get('finished') else 'not finished'}"


def register_kind(kind: ScenarioKind) -> ScenarioKind:
    """Register ``kind`` under ``kind.name``; raises ``ConfigError`` for a taken or empty name."""
    if not kind.name:
        raise ConfigError(f"scenario kind {kind!r} has no name")
    taken = _REGISTRY.get(kind.name)
    if taken is not None and taken is not kind:
        raise ConfigError(f"scenario kind {kind.name!r} is already registered ({type(taken).__name__})")
    _REGISTRY[kind.name] = kind
    return kind


def kind_names() -> list[str]:
    """Every kind a scenario may name: the built-in ones, then those registered, in order."""
    return [*BUILTIN_KINDS, *(k for k in _REGISTRY if k not in BUILTIN_KINDS)]


def get_kind(name: str) -> ScenarioKind:
    """The kind called ``name``; raises ``ConfigError`` listing the valid names."""
    kind = _REGISTRY.get(name)
    if kind is not None:
        return kind
    path = BUILTIN_KINDS.get(name) if isinstance(name, str) else None
    if path is None:
        check_text("scenario", "kind", name, choices=kind_names())  # raises, naming the valid kinds
    module, attr = path.split(":")
    return register_kind(getattr(importlib.import_module(module), attr))
