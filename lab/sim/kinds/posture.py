"""The ``posture`` kind: a script of keyframes, each a named pose moved to and held.

Tables: ``[[keyframes]]`` (:class:`KeyframeTable`), naming poses of ``[poses.*]``.  The robot
side is :class:`runtime.posture.PostureController`; the world does nothing (the run ends when
the script does).  No gait: ``--gait`` is refused.
"""

from __future__ import annotations

from dataclasses import dataclass

from ers7.errors import ConfigError
from ers7.validation import Items, Number, Table, Text, check_number, located
from lab.sim.kinds import ScenarioKind

KEYFRAME_KEYS = {"pose": Text(), "move_s": Number(0.0, 1e6), "hold_s": Number(0.0, 1e6), "name": Text()}


@dataclass(frozen=True)
class KeyframeTable:
    """One ``[[keyframes]]`` entry: move to pose ``pose`` in ``move_s``, hold it ``hold_s``;
    ``name`` (default: the pose's) is what the report calls it."""

    pose: str | None
    move_s: float = 1.0
    hold_s: float = 0.0
    name: str | None = None

    def __post_init__(self) -> None:
        for key in ("move_s", "hold_s"):
            check_number("keyframe", key, getattr(self, key), lo=0.0, hi=1e6)


@dataclass(frozen=True)
class PostureSettings:
    """A posture scenario's own tables: its keyframes, in order."""

    keyframes: tuple[KeyframeTable, ...] = ()


class PostureKind(ScenarioKind):
    name = "posture"
    settings_type = PostureSettings
    tables = {"keyframes": Items(Table(KEYFRAME_KEYS), what="a list of [[keyframes]] tables")}
    takes_gait = False

    def read(self, data, where) -> PostureSettings:
        frames = []
        for i, kf in enumerate(data.get("keyframes", [])):
            with located(where.sub(f"keyframes.{i + 1}")):
                frames.append(KeyframeTable(pose=kf.get("pose"), move_s=float(kf.get("move_s", 1.0)),
                                            hold_s=float(kf.get("hold_s", 0.0)), name=kf.get("name")))
        return PostureSettings(tuple(frames))

    def to_tables(self, settings: PostureSettings) -> dict:
        return {"keyframes": [{"pose": k.pose, "move_s": k.move_s, "hold_s": k.hold_s,
                               **({"name": k.name} if k.name is not None else {})} for k in settings.keyframes]}

    def check(self, scenario) -> None:
        defined = sorted(p.name for p in scenario.poses)
        for i, kf in enumerate(scenario.settings.keyframes):
            if kf.pose not in defined:
                raise ConfigError(f"{scenario.origin} keyframe {i + 1}: pose {kf.pose!r} is not defined; "
                                  f"defined: {', '.join(defined)}")

    def check_files(self, scenario) -> None:
        self.script(scenario)

    def script(self, scenario):
        """The robot-side script (:class:`runtime.posture.PostureScript`)."""
        from runtime.posture import Keyframe, PostureScript

        poses = scenario.poses_rad()
        return PostureScript([Keyframe(name=str(kf.name if kf.name is not None else kf.pose), pose_rad=poses[kf.pose],
                                       move_s=kf.move_s, hold_s=kf.hold_s)
                              for kf in scenario.settings.keyframes])

    def controller(self, scenario, gait, *, ring, seed, truth):
        from runtime.posture import PostureController

        if gait is not None:
            raise ConfigError(f"--gait applies to walk scenarios; {scenario.origin} is a {self.name} scenario")
        return PostureController(self.script(scenario))

    def headline(self, report) -> str:
        done = report.get("keyframes_done")
        n = len(done) if isinstance(done, (list, tuple)) else done
        return f"posture: {n} keyframes played" if n is not None else super().headline(report)


KIND = PostureKind()
