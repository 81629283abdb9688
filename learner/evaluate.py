"""Evaluators turn a batch of policies into scores by running trials on robots.

Back ends, chosen by name (an unknown name lists the valid ones):

* ``inline`` — one robot, in this process;
* ``process`` — a pool of N robots, one worker process each (the papers' three Aibos);
* ``ray`` — one Ray actor per robot, for when one machine is not enough (optional extra ``ray``).

A *policy evaluation* is the unit of work sent to a robot: all ``trials`` trials of one
candidate, averaged into its score (seeds 002/003: 3 trials per gait; seed 001: 12 per
acquisition policy). Trial j of candidate c in iteration i uses the seed
``trial_seed(run_seed, i, c, j)``, and results come back in candidate order whatever order robots
finish in, so every back end gives identical scores. Evaluators are context managers; ``close()``
is idempotent.
"""

from __future__ import annotations

import contextlib
import math
import os
import sys
from abc import ABC, abstractmethod
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from .errors import ConfigError, LearnerError, UnknownNameError
from .tasks import TaskSpec, trial_seed

__all__ = ["Evaluation", "Evaluator", "InlineEvaluator", "ProcessEvaluator", "RayEvaluator",
           "BACKENDS", "make_evaluator"]


@dataclass(frozen=True)
class Evaluation:
    """One policy evaluation: where it belongs (iteration, candidate), the policy, each trial's
    seed and score, and ``score`` = their mean."""

    iteration: int
    candidate: int
    policy: Mapping[str, float]
    trial_seeds: tuple[int, ...]
    trial_scores: tuple[float, ...]
    score: float

    def to_json(self) -> dict[str, Any]:
        """One ``evaluations.jsonl`` record."""
        return {
            "iteration": self.iteration,
            "candidate": self.candidate,
            "policy": dict(self.policy),
            "trial_seeds": list(self.trial_seeds),
            "trial_scores": list(self.trial_scores),
            "score": self.score,
        }

    @classmethod
    def from_json(cls, d: Mapping[str, Any]) -> Evaluation:
        """Inverse of :meth:`to_json`; raises ``KeyError``/``TypeError`` on malformed records."""
        return cls(
            int(d["iteration"]),
            int(d["candidate"]),
            {str(k): float(v) for k, v in d["policy"].items()},
            tuple(int(s) for s in d["trial_seeds"]),
            tuple(float(s) for s in d["trial_scores"]),
            float(d["score"]),
        )


def run_trials(task: Any, policy: Mapping[str, float], seeds: Sequence[int]) -> tuple[float, ...]:
    """Run one trial per seed on ``task``; raises :class:`LearnerError` on a NaN or infinite score."""
    out = []
    for s in seeds:
        v = float(task(policy, int(s)))
        if not math.isfinite(v):
            raise LearnerError(f"task returned {v} for trial seed {s}: a score must be a finite number")
        out.append(v)
    return tuple(out)


class Evaluator(ABC):
    """Base of the back ends: derives trial seeds, skips already-finished evaluations, reports
    each one as it finishes (``on_result``), and returns them in candidate order.

    ``robots`` ≥ 1, ``trials`` ≥ 1 and ``run_seed`` ≥ 0, else :class:`ConfigError`.
    """

    backend: str = ""

    def __init__(self, task: TaskSpec, *, trials: int = 1, run_seed: int = 0, robots: int = 1) -> None:
        for name, v, lo in (("trials", trials, 1), ("run_seed", run_seed, 0), ("robots", robots, 1)):
            if not isinstance(v, int) or v < lo:
                raise ConfigError(f"{name} = {v!r}: must be an integer ≥ {lo}")
        self.task_spec = task
        self.trials = trials
        self.run_seed = run_seed
        self.robots = robots
        self._closed = False

    def seeds(self, iteration: int, candidate: int) -> tuple[int, ...]:
        """The trial seeds of one candidate."""
        return tuple(trial_seed(self.run_seed, iteration, candidate, j) for j in range(self.trials))

    def evaluate(
        self,
        policies: Sequence[Mapping[str, float]],
        iteration: int,
        *,
        done: Mapping[int, Evaluation] | None = None,
        on_result: Callable[[Evaluation], None] | None = None,
    ) -> list[Evaluation]:
        """Evaluate ``policies`` (candidates 0…k−1 of ``iteration``), reusing any evaluation in
        ``done`` (by candidate index) whose policy matches, and calling ``on_result`` for each
        new one as it finishes. Returns all k in candidate order."""
        if self._closed:
            raise LearnerError(f"{self.backend} evaluator is closed")
        done = dict(done or {})
        result: dict[int, Evaluation] = {}
        jobs = []
        for c, p in enumerate(policies):
            prev = done.get(c)
            if prev is not None and dict(prev.policy) == dict(p):
                result[c] = prev
            else:
                jobs.append((c, dict(p), self.seeds(iteration, c)))
        for c, policy, seeds, scores in self._run(jobs):
            ev = Evaluation(iteration, c, policy, seeds, scores, sum(scores) / len(scores))
            result[c] = ev
            if on_result is not None:
                on_result(ev)
        return [result[c] for c in range(len(policies))]

    @abstractmethod
    def _run(self, jobs: list[tuple[int, dict, tuple[int, ...]]]):
        """Yield (candidate, policy, seeds, trial scores) for each job, in any order."""

    def close(self) -> None:
        """Release robots (idempotent)."""
        if not self._closed:
            self._closed = True
            self._close()

    def _close(self) -> None:
        pass

    def __enter__(self) -> Evaluator:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class InlineEvaluator(Evaluator):
    """One robot in this process (``robots`` is ignored beyond validation)."""

    backend = "inline"

    def __init__(self, task: TaskSpec, **kw: Any) -> None:
        super().__init__(task, **kw)
        self._task = task.build()

    def _run(self, jobs):
        for c, policy, seeds in jobs:
            yield c, policy, seeds, run_trials(self._task, policy, seeds)

    def _close(self) -> None:
        close = getattr(self._task, "close", None)
        if close is not None:
            close()


# Each worker process is one robot; its task lives in this module global of *that* process.
_WORKER_TASK: Any = None


def _worker_init(spec: TaskSpec) -> None:
    global _WORKER_TASK
    _WORKER_TASK = spec.build()


def _worker_run(job: tuple[int, dict, tuple[int, ...]]):
    c, policy, seeds = job
    return c, policy, seeds, run_trials(_WORKER_TASK, policy, seeds)


class ProcessEvaluator(Evaluator):
    """A pool of ``robots`` worker processes (spawned, so they share nothing with this one)."""

    backend = "process"

    def __init__(self, task: TaskSpec, **kw: Any) -> None:
        super().__init__(task, **kw)
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        self._pool = ProcessPoolExecutor(
            max_workers=self.robots,
            mp_context=multiprocessing.get_context("spawn"),
            initializer=_worker_init,
            initargs=(task,),
        )

    def _run(self, jobs):
        from concurrent.futures import as_completed
        from concurrent.futures.process import BrokenProcessPool

        try:
            futures = [self._pool.submit(_worker_run, j) for j in jobs]
        except BrokenProcessPool as e:
            raise LearnerError(f"the robot pool is broken (a worker died): {e}") from e
        try:
            for f in as_completed(futures):
                try:
                    yield f.result()
                except BrokenProcessPool as e:
                    raise LearnerError(f"a robot worker process died: {e}") from e
        finally:
            for f in futures:
                f.cancel()

    def _close(self) -> None:
        self._pool.shutdown(wait=True, cancel_futures=True)


class RayEvaluator(Evaluator):
    """One Ray actor per robot; each task sent to an actor is one whole policy evaluation.

    With ``address`` (or Ray's ``RAY_ADDRESS``) it joins that cluster; otherwise it starts a local
    Ray runtime (``num_cpus=robots``) bound to 127.0.0.1 only, unless one is already initialised,
    and shuts down only what it started. Raises :class:`ConfigError` when Ray is not installed.
    """

    backend = "ray"

    def __init__(self, task: TaskSpec, *, address: str | None = None, **kw: Any) -> None:
        super().__init__(task, **kw)
        address = address or os.environ.get("RAY_ADDRESS") or None
        try:
            with _ray_on_loopback(address is None):
                import ray
        except ImportError as e:
            raise ConfigError("backend 'ray' needs the optional package ray: pip install 'ers7[ray]'") from e
        self._ray = ray
        self._started = False
        if not ray.is_initialized():
            common = {"include_dashboard": False, "log_to_driver": False, "configure_logging": False}
            if address is not None:
                ray.init(address=address, **common)
            else:
                with _ray_on_loopback(True):
                    ray.init(num_cpus=self.robots, **common)
            self._started = True
        actor = ray.remote(num_cpus=1)(_RayRobot)
        self._actors = [actor.remote(task) for _ in range(self.robots)]

    def _run(self, jobs):
        ray = self._ray
        queue = list(jobs)
        running: dict[Any, Any] = {}
        idle = list(self._actors)
        while queue or running:
            while queue and idle:
                a = idle.pop()
                running[a.run.remote(queue.pop(0))] = a
            ready, _ = ray.wait(list(running), num_returns=1)
            for ref in ready:
                idle.append(running.pop(ref))
                yield ray.get(ref)

    def _close(self) -> None:
        for a in self._actors:
            self._ray.kill(a)
        self._actors = []
        if self._started:
            self._ray.shutdown()


# Ray's switch for a single-node runtime on the loopback interface: with it off, the node's IP is
# 127.0.0.1 and the GCS, raylet and workers listen there only (Ray names it for Windows and macOS,
# where it is off by default); its processes inherit it from the environment when they start.
_RAY_LOOPBACK_ENV = "RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER"


@contextlib.contextmanager
def _ray_on_loopback(on: bool):
    """While starting a local Ray runtime, keep it on 127.0.0.1 (restores the environment after)."""
    if not on:
        yield
        return
    old = os.environ.get(_RAY_LOOPBACK_ENV)
    os.environ[_RAY_LOOPBACK_ENV] = "0"
    constants = sys.modules.get("ray._private.ray_constants")
    old_const = getattr(constants, "ENABLE_RAY_CLUSTER", None)
    if constants is not None:  # ray was imported before: its constant was read then
        constants.ENABLE_RAY_CLUSTER = False
    try:
        yield
    finally:
        if old is None:
            os.environ.pop(_RAY_LOOPBACK_ENV, None)
        else:
            os.environ[_RAY_LOOPBACK_ENV] = old
        constants = sys.modules.get("ray._private.ray_constants")
        if constants is not None:  # back to what this process's environment says
            constants.ENABLE_RAY_CLUSTER = old_const if old_const is not None else (
                old.lower() in ("1", "true") if old is not None else not constants.IS_WINDOWS_OR_OSX)


class _RayRobot:
    """A Ray actor holding one task instance (one simulated robot)."""

    def __init__(self, spec: TaskSpec) -> None:
        self.task = spec.build()

    def run(self, job):
        c, policy, seeds = job
        return c, policy, seeds, run_trials(self.task, policy, seeds)


BACKENDS: dict[str, type[Evaluator]] = {
    "inline": InlineEvaluator,
    "process": ProcessEvaluator,
    "ray": RayEvaluator,
}


def make_evaluator(backend: str, task: TaskSpec, **kw: Any) -> Evaluator:
    """The evaluator ``backend`` (``inline``, ``process``, ``ray``) for ``task``; raises
    :class:`UnknownNameError` listing the valid back ends."""
    try:
        cls = BACKENDS[backend]
    except KeyError:
        raise UnknownNameError("backend", backend, BACKENDS) from None
    return cls(task, **kw)
