"""Gymnasium environments on the whole stack: ``ers7/Acquisition-v0`` and ``ers7/AcquisitionPolicy-v0``.

Importing this module registers both ids with :func:`gymnasium.register` (entry points
``lab.gym.envs:AcquisitionEnv`` and ``lab.gym.envs:AcquisitionPolicyEnv``); ``gymnasium.make`` also
imports it itself when given ``"lab.gym.envs:ers7/Acquisition-v0"``.  Gymnasium >= 1.0 has no
plugin entry points, so nothing is registered by ``import gymnasium`` alone.

* :class:`AcquisitionEnv` -- the agent stands where the Fig 3 behaviour stands: it reads the
  robot's own percepts and hands the motion engine the requests the behaviours hand it.  The
  body, field, camera, bus, link, perception and motion engine are those of ``ers7 run
  scenarios/acquire.toml`` (built by :mod:`lab.sim.assembly`, stepped by
  :class:`lab.sim.session.Session`); only the behaviour is replaced.
* :class:`AcquisitionPolicyEnv` -- one step is one whole Fig 3 trial of the five (or four)
  policy parameters, run by the learner's own task (:class:`lab.experiments.tasks.AcquisitionTask`), for
  bandit and black-box methods.

Both draw every seed from the generator ``reset(seed=...)`` seeds (no wall clock, no global
RNG): two rollouts from the same seed and actions are equal.  ``docs/gym.md`` has the spaces,
their units and an example.

>>> import gymnasium as gym
>>> gym.spec("ers7/AcquisitionPolicy-v0").entry_point
'lab.gym.envs:AcquisitionPolicyEnv'
"""

from __future__ import annotations

import itertools
import math
import queue
import threading
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from behaviors.acquire import OUTCOMES, AcquisitionConfig, head_tilt_says
from behaviors.motion_port import MotionPort
from ers7 import spec
from ers7.errors import ConfigError, Ers7Error
from lab.experiments.tasks import AcquisitionTask
from lab.paths import SCENARIOS_DIR
from lab.process import one_core_per_robot
from lab.sim.scenario import Scenario, as_scenario
from lab.sim.session import Session
from runtime.motion import Capture, FIG7_LEARNED, HeadPosture, MotionEngine, Stand, TurnInPlace, Walk
from runtime.motion.requests import MAX_TURN_RATE_RAD_S

__all__ = ["AcquisitionEnv", "AcquisitionPolicyEnv", "BoxActions", "OBSERVATION_NAMES", "BOX_ACTION_NAMES",
           "EnvError"]

_channels = itertools.count()
_HEAD = tuple(spec.joint_index(n) for n in spec.HEAD_JOINTS)  # tilt1, pan, tilt2
_HEAD_LO = np.array([spec.JOINT_MIN_RAD[j] for j in _HEAD])
_HEAD_HI = np.array([spec.JOINT_MAX_RAD[j] for j in _HEAD])

#: :class:`AcquisitionEnv`'s observation, in order: (name, low, high).  Distances from the neck
#: (as the behaviour's capture distances are), robot frame, bearings + left.  An sd of 10 m (or pi)
#: means the ball has not been seen this episode.
OBSERVATION = (
    ("ball_valid", 0.0, 1.0),                    # 1: the world model's ball is recent enough to act on
    ("ball_distance_mm", 0.0, 10_000.0),
    ("ball_bearing_rad", -math.pi, math.pi),
    ("ball_distance_sd_mm", 0.0, 10_000.0),      # the ball filter's 1-sigma, along the line of sight
    ("ball_bearing_sd_rad", 0.0, math.pi),
    ("ball_unseen_s", 0.0, 10_000.0),            # since the ball was last seen (or the episode began)
    ("neck_tilt1_rad", _HEAD_LO[0], _HEAD_HI[0]),  # measured; the head-tilt capture sensor
    ("neck_pan_rad", _HEAD_LO[1], _HEAD_HI[1]),
    ("neck_tilt2_rad", _HEAD_LO[2], _HEAD_HI[2]),
    ("capturing", 0.0, 1.0),                     # 1 once the capture motion was asked for
)
OBSERVATION_NAMES = tuple(n for n, _, _ in OBSERVATION)
LEG_MODES = ("stand", "walk", "turn")


class EnvError(Ers7Error):
    """The simulation behind an environment failed (the cause is chained)."""


class _Stopped(Exception):
    """Raised inside the runtime's update to unwind the simulation thread at ``close()``."""


class _AgentController:
    """The robot's controller with the behaviour taken out (a :class:`runtime.controller.RobotController`).

    Each 32 ms buffer: the percepts take the buffer's input, then ``handoff()`` (the environment)
    returns the (legs, head) requests to forward -- the same door the behaviours use
    (:class:`behaviors.motion_port.MotionPort`) -- and the motion engine fills the buffer.
    """

    finished = False

    def __init__(self, gait, percepts, handoff) -> None:
        self.engine = MotionEngine(gait)
        self.motion = MotionPort(self.engine)
        self.percepts = percepts
        self.handoff = handoff
        self.inp = None
        self.buffers = 0

    @property
    def perception(self):
        return self.percepts.perception

    @property
    def state_path(self) -> str:
        return "agent"

    def update(self, inp):
        self.percepts.update(inp)
        self.inp = inp
        legs, head = self.handoff()
        self.motion.legs(legs)
        self.motion.head(head)
        self.buffers += 1
        return self.engine.step_buffer(inp.frame_times_s)

    def on_link_lost(self) -> None:  # lockstep in one process: the link cannot go quiet
        pass

    def on_link_restored(self) -> None:
        pass

    def report_dict(self) -> dict:
        return {"buffers": self.buffers, "state": self.state_path}


class _Episode:
    """One episode's stack -- buses, world, camera ring, body node, link -- served on a thread.

    The link calls the controller inside :meth:`lab.sim.session.Session.step`, and the controller must
    answer with the buffer's commands, so the agent's action has to arrive *inside* that call:
    the lockstep loop runs on its own thread and hands over to the caller at every buffer (one
    side runs at a time, so it is as deterministic as ``ers7 run``).  An error on that thread is
    handed over too and raised by :meth:`act` as :class:`EnvError`.  ``close()`` is idempotent.
    """

    def __init__(self, sc, gait, seed: int, bus_url: str) -> None:
        self._ready: queue.SimpleQueue = queue.SimpleQueue()
        self._actions: queue.SimpleQueue = queue.SimpleQueue()
        self._thread: threading.Thread | None = None
        self._closed = False
        self.session = Session(sc, bus_url=bus_url, seed=seed, gait=gait, controller=self._agent)
        self.world, self.controller, self.node = self.session.world, self.session.controller, self.session.node
        self._thread = threading.Thread(target=self._serve, name="ers7-gym-lockstep", daemon=True)
        self._thread.start()
        try:
            self._wait()
        except BaseException:
            self.close()
            raise

    def _agent(self, session: Session) -> _AgentController:
        """The robot side: the agent's controller, seeing through the session's camera."""
        from lab.sim.kinds.acquire import seeing_percepts

        sc = session.scenario
        # the behaviour's percepts without the localiser: its pose only picks the kick side
        percepts = seeing_percepts(session.camera.ring, 0, localiser=False, colour_table=sc.colour_table_path)
        return _AgentController(sc.kind_spec.gait(sc, session.gait), percepts, self._handoff)

    def _serve(self) -> None:
        try:
            while True:
                self.session.step()
        except _Stopped:
            pass
        except BaseException as e:  # handed to the caller, never lost with the thread
            self._ready.put(e)

    def _handoff(self):
        self._ready.put(None)
        msg = self._actions.get()
        if msg is None:
            raise _Stopped
        return msg

    def _wait(self) -> None:
        msg = self._ready.get()
        if msg is not None:
            self._thread.join()
            raise EnvError(f"the simulation stopped: {type(msg).__name__}: {msg}") from msg

    def act(self, legs, head) -> None:
        """Fill the waiting buffer with these requests, play it, and wait for the next buffer's input."""
        if self._closed or not self._thread.is_alive():
            raise EnvError("the episode's simulation is not running")
        self._actions.put((legs, head))
        self._wait()

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        if self._thread is not None and self._thread.is_alive():
            self._actions.put(None)
            self._thread.join()
        self.session.close()


def _seed(rng: np.random.Generator) -> int:
    return int(rng.integers(0, 2**31 - 1))


def _bus_url(bus: str) -> str:
    if bus not in ("local", "virtual"):
        raise ConfigError(f"bus {bus!r} is not valid; valid: local, virtual (in-process, lockstep)")
    return f"{bus}:gym{next(_channels)}"


class AcquisitionEnv(gym.Env):
    """``ers7/Acquisition-v0``: the agent in the behaviour's place approaches and captures the ball, a buffer a step.

    The runtime decides once per 32 ms command buffer (the camera runs at 30 Hz, so nearly every
    step brings one new frame; about one in 25 brings none): a step fills one buffer with the
    action's motion requests and returns the percepts of the next.  Observation: a float32 vector
    named by :data:`OBSERVATION_NAMES` (units in the names).  Action, a ``Dict``: ``legs``
    (0 stand, 1 walk, 2 turn in place), ``walk`` = (``speed_fraction`` in [-1, 1], ``turn_deg``
    in [-90, 90]) for :class:`~runtime.motion.Walk`, ``turn_rate_rad_s`` for
    :class:`~runtime.motion.TurnInPlace`, ``head`` = (tilt1, pan, tilt2) rad for
    :class:`~runtime.motion.HeadPosture`, ``capture`` (1 starts the capture motion, which then
    holds the head).  Once the capture motion has settled (the behaviour's timing,
    :class:`~behaviors.acquire.AcquisitionConfig`), the head-tilt sensor decides: reward 1 and
    terminated if the robot counts a capture, else reward 0 and terminated; truncated after
    ``max_episode_s`` of robot time.  Each episode is a fresh world from ``scenario`` (default
    ``scenarios/acquire.toml``: random open-field starts).  ``info`` carries ``robot_time_s`` and,
    at the end, ``captured`` (the robot's count) and ``ball_held_truth`` (ground truth's).
    ``render_mode="rgb_array"``: :meth:`render` returns the robot's newest camera frame (RGB,
    uint8, 160 x 208).  ``capture`` is sticky, as the behaviour's is: random actions would start it
    within the first steps; ``capture_within_mm`` (None: off) takes a capture only while the
    robot's own ball is valid and that near, so random exploration walks and looks first.  Raises
    ``ConfigError`` for a bad argument, :class:`EnvError` if the simulation fails.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 1.0 / spec.BUFFER_S}

    def __init__(self, gait: str | None = None, max_episode_s: float = 60.0, bus: str = "local",
                 scenario: Scenario | str | Path = SCENARIOS_DIR / "acquire.toml", render_mode: str | None = None,
                 capture_within_mm: float | None = None) -> None:
        if capture_within_mm is not None and (isinstance(capture_within_mm, bool)
                                              or not isinstance(capture_within_mm, (int, float))
                                              or not 0.0 < capture_within_mm < 1e5):
            raise ConfigError(f"capture_within_mm = {capture_within_mm!r}: must be a positive distance in mm, or None")
        # a capture asked for while the robot's own ball is not valid and this near is ignored (None: every one
        # is taken, as the Fig 3 behaviour's own capture is): random exploration then walks and looks first
        self.capture_within_mm = None if capture_within_mm is None else float(capture_within_mm)
        if render_mode not in (None, *self.metadata["render_modes"]):
            raise ConfigError(f"render_mode {render_mode!r} is not valid; valid: None, "
                              f"{', '.join(self.metadata['render_modes'])}")
        one_core_per_robot()
        self.render_mode = render_mode
        if isinstance(max_episode_s, bool) or not isinstance(max_episode_s, (int, float)) \
                or not 0.0 < max_episode_s < 1e6:
            raise ConfigError(f"max_episode_s = {max_episode_s!r}: must be a positive number of seconds")
        self._scenario = as_scenario(scenario)
        if self._scenario.kind != "acquire":
            raise ConfigError(f"scenario {scenario}: kind {self._scenario.kind!r}, need 'acquire'")
        faults = self._scenario.faults
        if faults.any or faults.camera:
            raise ConfigError(f"scenario {scenario}: a [faults] table is not supported by the environment "
                              "(it would be silently ignored)")
        self._scenario.kind_spec.gait(self._scenario, gait)  # the gait loads now, not at the first reset
        self.gait, self.max_episode_s, self.bus = gait, float(max_episode_s), bus
        _bus_url(bus)
        self.config = AcquisitionConfig()  # the capture check's timing and threshold
        lo = np.array([lo for _, lo, _ in OBSERVATION], dtype=np.float32)
        hi = np.array([hi for _, _, hi in OBSERVATION], dtype=np.float32)
        self.observation_space = spaces.Box(lo, hi, dtype=np.float32)
        self.action_space = spaces.Dict({
            "legs": spaces.Discrete(len(LEG_MODES)),
            "walk": spaces.Box(np.array([-1.0, -90.0], dtype=np.float32),
                               np.array([1.0, 90.0], dtype=np.float32), dtype=np.float32),
            "turn_rate_rad_s": spaces.Box(-MAX_TURN_RATE_RAD_S, MAX_TURN_RATE_RAD_S, (1,), dtype=np.float32),
            "head": spaces.Box(_HEAD_LO.astype(np.float32), _HEAD_HI.astype(np.float32), dtype=np.float32),
            "capture": spaces.Discrete(2),
        })
        self._ep: _Episode | None = None
        self._done = False

    # --- the episode ---------------------------------------------------------------------------

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self._close_episode()
        self._ep = _Episode(self._scenario, self.gait, _seed(self.np_random), _bus_url(self.bus))
        self._t0_s = self._ep.controller.inp.sim_time_s
        self._capture_t0_s: float | None = None
        self._settled_at_s: float | None = None
        self._done = False
        return self._observe(), {"robot_time_s": self._t0_s}

    def step(self, action):
        if self._ep is None or self._done:
            raise gym.error.ResetNeeded("call reset() before step(), and again after an episode ends")
        legs, head = self._requests(action)
        ctl = self._ep.controller
        if head is None and self._capture_t0_s is None and self.capture_within_mm is not None:
            b = ctl.percepts.ball()
            if not (b.valid and b.distance_mm <= self.capture_within_mm):
                head = self._held_head()  # not near enough by the robot's own belief: the head stays
        if head is None and self._capture_t0_s is None:
            self._capture_t0_s = ctl.inp.sim_time_s  # the buffer the Capture fills
        if self._capture_t0_s is not None:
            head = Capture()
        self._ep.act(legs, head)
        t = ctl.inp.sim_time_s
        info: dict[str, Any] = {"robot_time_s": t}
        terminated, reward = False, 0.0
        if self._capture_t0_s is not None:
            captured = self._capture_check(t)
            if captured is not None:
                terminated, reward = True, float(captured)
                info["captured"] = captured
                info["ball_held_truth"] = bool(self._ep.world.ground_truth()["ball_held"])
        truncated = not terminated and t - self._t0_s >= self.max_episode_s - 1e-9
        self._done = terminated or truncated
        return self._observe(), reward, terminated, truncated, info

    def _requests(self, action):
        """(legs, head) motion requests of an action; the head is None when the action captures."""
        try:
            mode = int(np.asarray(action["legs"]).reshape(()))
            walk = np.asarray(action["walk"], dtype=float).reshape(2)
            rate = float(np.asarray(action["turn_rate_rad_s"], dtype=float).reshape(()))
            head = np.asarray(action["head"], dtype=float).reshape(3)
            capture = int(np.asarray(action["capture"]).reshape(()))
        except (KeyError, TypeError, ValueError) as e:
            raise ValueError(f"action {action!r} does not fit the action space {self.action_space}") from e
        if mode not in range(len(LEG_MODES)) or capture not in (0, 1):
            raise ValueError(f"action legs = {mode!r}, capture = {capture!r}: legs in 0..2, capture 0 or 1")
        if mode == 0:
            legs = Stand()
        elif mode == 1:
            legs = Walk(speed_fraction=float(np.clip(walk[0], -1.0, 1.0)), turn_deg=float(np.clip(walk[1], -90, 90)))
        else:
            legs = TurnInPlace(float(np.clip(rate, -MAX_TURN_RATE_RAD_S, MAX_TURN_RATE_RAD_S)))
        if capture:
            return legs, None
        h = np.clip(head, _HEAD_LO, _HEAD_HI)
        return legs, HeadPosture(tilt1_rad=float(h[0]), pan_rad=float(h[1]), tilt2_rad=float(h[2]))

    def _held_head(self) -> HeadPosture:
        """The head where it is (measured), for a capture the gate refused."""
        h = np.clip(self._ep.controller.inp.joints.angles_rad[list(_HEAD)], _HEAD_LO, _HEAD_HI)
        return HeadPosture(tilt1_rad=float(h[0]), pan_rad=float(h[1]), tilt2_rad=float(h[2]))

    def _capture_check(self, t_s: float) -> bool | None:
        """The behaviour's capture check (``AcquisitionTrials._capture_action``): once the commanded
        head has arrived plus ``capture_settle_s``, or after ``capture_check_max_s``, what does its
        head-tilt sensor say (:func:`behaviors.acquire.head_tilt_says`)?  None: not yet."""
        c, ctl = self.config, self._ep.controller
        elapsed = t_s - self._capture_t0_s
        if self._settled_at_s is None and elapsed > 0.0 and ctl.motion.head_settled:
            self._settled_at_s = t_s
        ready = ((self._settled_at_s is not None and t_s - self._settled_at_s >= c.capture_settle_s)
                 or elapsed >= c.capture_check_max_s)
        if not ready:
            return None
        return head_tilt_says(ctl.inp.joints.angles_rad, c.tilt_block_margin_deg)[0]

    def _observe(self) -> np.ndarray:
        ctl = self._ep.controller
        inp, b = ctl.inp, ctl.percepts.ball()
        bf = ctl.perception.world.ball
        x, y = float(bf.x[0]), float(bf.x[1])
        r = max(math.hypot(x, y), 1e-6)
        cov = bf.P[:2, :2]
        j_r, j_b = np.array([x / r, y / r]), np.array([-y / r**2, x / r**2])
        seen = b.last_seen_s if b.last_seen_s is not None else self._t0_s
        head = inp.joints.angles_rad[list(_HEAD)]
        obs = np.array([float(b.valid), b.distance_mm, b.bearing_rad,
                        math.sqrt(max(0.0, float(j_r @ cov @ j_r))), math.sqrt(max(0.0, float(j_b @ cov @ j_b))),
                        inp.sim_time_s - seen, *head, float(self._capture_t0_s is not None)])
        return np.clip(obs, self.observation_space.low, self.observation_space.high).astype(np.float32)

    def render(self):
        """The robot's newest camera frame as RGB (H, W, 3) uint8 (black before the first frame);
        None unless ``render_mode="rgb_array"``."""
        if self.render_mode != "rgb_array":
            return None
        from ers7.contract.frame_ring import DEFAULT_SHAPE

        last = self._ep.node.camera.last if self._ep is not None else None
        if last is None:
            return np.zeros(DEFAULT_SHAPE, dtype=np.uint8)
        from lab.media.video import yuv_to_bgr

        return np.ascontiguousarray(yuv_to_bgr(last.yuv)[..., ::-1])

    def _close_episode(self) -> None:
        if self._ep is not None:
            self._ep.close()
            self._ep = None

    def close(self) -> None:
        """Close the episode's buses, world and camera ring (idempotent)."""
        self._close_episode()
        super().close()


#: :class:`BoxActions`' action, in order: (name, the physical value at -1, at +1).  ``legs`` and
#: ``capture`` are cut into bins (``legs``: [-1, -1/3) stand, [-1/3, 1/3) walk, [1/3, 1] turn;
#: ``capture``: >= 0 captures); the others map linearly onto their request's range.
BOX_ACTIONS = (
    ("legs", -1.0, 1.0),
    ("walk_speed_fraction", -1.0, 1.0),
    ("walk_turn_deg", -90.0, 90.0),
    ("turn_rate_rad_s", -MAX_TURN_RATE_RAD_S, MAX_TURN_RATE_RAD_S),
    ("head_tilt1_rad", float(_HEAD_LO[0]), float(_HEAD_HI[0])),
    ("head_pan_rad", float(_HEAD_LO[1]), float(_HEAD_HI[1])),
    ("head_tilt2_rad", float(_HEAD_LO[2]), float(_HEAD_HI[2])),
    ("capture", -1.0, 1.0),
)
BOX_ACTION_NAMES = tuple(n for n, _, _ in BOX_ACTIONS)


class BoxActions(gym.ActionWrapper):
    """``ers7/Acquisition-v0`` with one float32 ``Box(8)`` action in [-1, 1], for libraries that take
    no ``Dict`` actions (Stable-Baselines3's PPO and SAC want a normalised ``Box``).

    Each component, named by :data:`BOX_ACTION_NAMES`, maps onto the ``Dict`` action
    (:data:`BOX_ACTIONS`): ``legs`` in three equal bins (stand, walk, turn), ``capture`` from 0
    up, the rest linearly onto their ranges; values outside [-1, 1] are clipped first, as a
    Gaussian policy's samples can be.  Raises ``ValueError`` naming an action of the wrong shape or
    with a NaN.

    >>> import numpy as np
    >>> BoxActions.to_dict(np.array([0.0, 0.5, -1.0, 0.0, 1.0, 0.0, -1.0, -0.2]))["legs"]
    1
    """

    _LO = np.array([lo for _, lo, _ in BOX_ACTIONS])
    _HI = np.array([hi for _, _, hi in BOX_ACTIONS])

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        if not isinstance(env.unwrapped, AcquisitionEnv):
            raise ConfigError(f"BoxActions wraps ers7/Acquisition-v0, not {env.unwrapped!r}")
        self.action_space = spaces.Box(-1.0, 1.0, (len(BOX_ACTIONS),), dtype=np.float32)

    @classmethod
    def to_dict(cls, action) -> dict:
        """The ``Dict`` action of a ``Box(8)`` one."""
        a = np.asarray(action, dtype=float)
        if a.shape != (len(BOX_ACTIONS),) or not np.all(np.isfinite(a)):
            raise ValueError(f"action {action!r}: need {len(BOX_ACTIONS)} finite numbers "
                             f"({', '.join(BOX_ACTION_NAMES)})")
        a = np.clip(a, -1.0, 1.0)
        v = cls._LO + (a + 1.0) * 0.5 * (cls._HI - cls._LO)
        return {"legs": min(int((a[0] + 1.0) * 1.5), len(LEG_MODES) - 1),
                "walk": v[1:3].astype(np.float32),
                "turn_rate_rad_s": v[3:4].astype(np.float32),
                "head": v[4:7].astype(np.float32),
                "capture": int(a[7] >= 0.0)}

    def action(self, action) -> dict:
        return self.to_dict(action)


class AcquisitionPolicyEnv(gym.Env):
    """``ers7/AcquisitionPolicy-v0``: one step is one seed 000 Fig 3 acquisition trial of a policy.

    Action: a float32 ``Box`` over the learner's policy space (``acquisition5`` for the
    ``head_tilt`` sensor: ``slowdown_dist_mm``, ``slowdown_factor``, ``capture_angle_deg``,
    ``capture_dist_mm``, ``turn_cutoff_deg``; ``acquisition4``, without the last, for
    ``chest_ir``), with that space's bounds; ``names`` gives the order.  Each step runs one trial
    through the whole stack with :class:`lab.experiments.tasks.AcquisitionTask` (exactly what ``ers7 learn
    --task acquisition`` scores, from ``scenarios/acquire.toml``'s random open-field start), its
    trial seed drawn from the seeded generator.  Reward 1 if the robot counts a capture, else 0.
    Observation: one-hot of the previous trial's outcome, index 0 = none yet, then
    :data:`behaviors.acquire.OUTCOMES`.  An episode is ``trials_per_episode`` trials (default
    12, the seeds' n per policy), then truncated.  ``info``: the trial's ``outcome``, ground
    truth's ``truth``, ``trial_seed``, ``robot_time_s`` and the ``policy`` run.  Raises
    ``ConfigError`` for a bad argument.
    """

    metadata = {"render_modes": []}

    def __init__(self, gait: str = FIG7_LEARNED, capture_sensor: str = "head_tilt",
                 trial_timeout_s: float = 60.0, trials_per_episode: int = 12) -> None:
        if isinstance(trials_per_episode, bool) or not isinstance(trials_per_episode, int) \
                or trials_per_episode < 1:
            raise ConfigError(f"trials_per_episode = {trials_per_episode!r}: must be a whole number >= 1")
        if isinstance(trial_timeout_s, bool) or not isinstance(trial_timeout_s, (int, float)) \
                or not 0.0 < trial_timeout_s < 1e5:
            raise ConfigError(f"trial_timeout_s = {trial_timeout_s!r}: must be a positive number of seconds")
        self.task = AcquisitionTask(trials=1, capture_sensor=capture_sensor, gait=gait,
                                    trial_timeout_s=trial_timeout_s)
        space = self.task.space
        self.names = space.names
        self.action_space = spaces.Box(space.lower.astype(np.float32), space.upper.astype(np.float32),
                                       dtype=np.float32)
        self.observation_space = spaces.Box(0.0, 1.0, (len(OUTCOMES) + 1,), dtype=np.float32)
        self.trials_per_episode = trials_per_episode
        self._space = space
        self._trials = 0
        self._closed = False

    def _obs(self, outcome: str | None) -> np.ndarray:
        o = np.zeros(len(OUTCOMES) + 1, dtype=np.float32)
        o[0 if outcome is None else 1 + OUTCOMES.index(outcome)] = 1.0
        return o

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self._trials = 0
        return self._obs(None), {}

    def step(self, action):
        if self._closed:
            raise gym.error.ResetNeeded("the environment is closed")
        x = np.asarray(action, dtype=float).reshape(-1)
        if x.shape != (self._space.dim,) or not np.all(np.isfinite(x)):
            raise ValueError(f"action {action!r}: need {self._space.dim} finite values ({', '.join(self.names)})")
        policy = self._space.to_dict(self._space.clamp(x))
        trial_seed = _seed(self.np_random)
        r = self.task.report(policy, trial_seed)
        result = r["results"][0] if r["results"] else {}
        outcome = result.get("outcome")
        self._trials += 1
        info = {"outcome": outcome, "truth": result.get("truth"), "trial_seed": trial_seed,
                "robot_time_s": r["robot_time_s"], "policy": policy}
        return (self._obs(outcome), float(r["captures"]), False, self._trials >= self.trials_per_episode, info)

    def close(self) -> None:
        """Remove the task's temporary folder (idempotent; each trial closes its own bus and ring)."""
        if not self._closed:
            self._closed = True
            self.task.close()
        super().close()


#: the registered episode lengths, in steps: the defaults' own limits (60 s of 32 ms buffers; 12
#: trials), so gymnasium's TimeLimit and the env's own truncation agree; a make() with another
#: max_episode_s or trials_per_episode should pass max_episode_steps to match
MAX_EPISODE_STEPS = {"ers7/Acquisition-v0": int(round(60.0 / spec.BUFFER_S)), "ers7/AcquisitionPolicy-v0": 12}

for _id, _entry in (("ers7/Acquisition-v0", "lab.gym.envs:AcquisitionEnv"),
                    ("ers7/AcquisitionPolicy-v0", "lab.gym.envs:AcquisitionPolicyEnv")):
    if _id not in gym.registry:
        gym.register(id=_id, entry_point=_entry, max_episode_steps=MAX_EPISODE_STEPS[_id])
