"""Layered experiments as data (seed 000 §2.2): the experiment file's schema, read and checked.

An experiment file (``experiments/chin-pinch.toml``, ``kind = "layered"``) declares each layer by
the seed's five fields -- ``F`` features, ``O`` outputs, ``T`` training examples, ``M`` learning
method, ``h`` the learned hypothesis -- as text, beside the settings that run it: L1's task,
optimiser and budget, one L1 run per gait (``[layers.L1.gaits.a]``, or ``from_gait = "l1_a"`` to
take a shipped gait as h1 instead of learning it), L2's task, optimiser, space and iterations, and
the ``[evaluation]``: the initial and the best learned policy, ``repeats`` evaluations of
``trials`` trials each with Welch's t-test; Fig 4, one ``trials``-trial evaluation of each
iteration's base policy (on ``curve_gaits``); the policy learned on ``transfer_from`` tried on
``transfer_to`` (Table 4).  :class:`Experiment` is the file as a frozen object; the run is
:mod:`lab.experiments.layered.run`, what it measured :mod:`lab.experiments.layered.results`.

**Seeds.** Each gait's L1 run, L2 run and evaluation take a seed derived from the run seed, the
stage and the gait's key (:func:`derived_seed`), unless the gait's table gives its L1 ``seed``.

>>> derived_seed(7, "l2", "a") == derived_seed(7, "l2", "a") != derived_seed(7, "l2", "b")
True
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ers7.errors import ConfigError
from ers7.validation import read_toml
from learner.config import RunConfig
from learner.tasks import TaskSpec
from runtime.motion import FIG7_INITIAL

__all__ = ["Layer", "GaitSource", "EvaluationPlan", "Experiment", "load_experiment", "open_run", "derived_seed",
           "EXPERIMENT_FORMAT", "KIND", "GROUP_CURVE", "GROUP_INITIAL", "GROUP_LEARNED", "GROUP_TRANSFER"]

EXPERIMENT_FORMAT = "ers7.experiment"
KIND = "layered"
GROUP_CURVE, GROUP_INITIAL, GROUP_LEARNED, GROUP_TRANSFER = 100, 1000, 2000, 3000
_STAGES = {"l1": 1, "l2": 2, "eval": 3}
_DESCRIPTIVE = ("F", "O", "T", "M", "h")
_TOP_KEYS = {"kind", "name", "description", "seed", "layers", "evaluation"}
_L1_KEYS = set(_DESCRIPTIVE) | {"task", "optimiser", "budget_evaluations", "trials_per_policy", "initial_gait",
                                "gaits"}
_L2_KEYS = set(_DESCRIPTIVE) | {"task", "optimiser", "space", "iterations"}
_GAIT_KEYS = {"seed", "from_gait"}
_EVAL_KEYS = {"trials", "chunk_trials", "repeats", "curve_gaits", "best", "transfer_from", "transfer_to"}


def derived_seed(run_seed: int, stage: str, gait: str) -> int:
    """The seed of one stage (``l1``, ``l2``, ``eval``) on one gait, from the run seed (0 … 2³¹−1)."""
    words = np.random.SeedSequence([int(run_seed), _STAGES[stage], *gait.encode()]).generate_state(1)
    return int(words[0]) >> 1


def _where(source: str, key: str, value: Any) -> str:
    return f"{source}: {key} = {value!r}"


def _check_keys(table: Mapping[str, Any], allowed: set[str], source: str, prefix: str) -> None:
    for k, v in table.items():
        if k not in allowed:
            raise ConfigError(f"{_where(source, prefix + k, v)}: unknown key; valid: {', '.join(sorted(allowed))}")


def _table(data: Mapping[str, Any], key: str, source: str, prefix: str = "") -> dict[str, Any]:
    v = data.get(key, {})
    if not isinstance(v, Mapping):
        raise ConfigError(f"{_where(source, prefix + key, v)}: must be a table")
    return dict(v)


def _int(data: Mapping[str, Any], key: str, default: int, lo: int, source: str, prefix: str = "") -> int:
    v = data.get(key, default)
    if isinstance(v, bool) or not isinstance(v, int) or v < lo:
        raise ConfigError(f"{_where(source, prefix + key, v)}: must be an integer ≥ {lo}")
    return v


def _text(data: Mapping[str, Any], source: str, prefix: str) -> dict[str, str]:
    out = {}
    for k in _DESCRIPTIVE:
        v = data.get(k, "")
        if not isinstance(v, str):
            raise ConfigError(f"{_where(source, prefix + k, v)}: must be text (seed 000 §2.2's {k})")
        out[k] = v
    return out


@dataclass(frozen=True)
class Layer:
    """One learned layer: the seed's F, O, T, M, h (text, in ``text``) and the learner run that
    makes it (task, optimiser, space overrides, trials per policy, budget in evaluations)."""

    name: str
    text: Mapping[str, str]
    task: Mapping[str, Any]
    optimiser: Mapping[str, Any]
    space: Mapping[str, Any]
    trials_per_policy: int
    budget_evaluations: int

    def run_config(self, seed: int, source: str, **task_params: Any) -> RunConfig:
        """The learner's configuration of this layer's run with ``seed`` (task params added).
        Raises :class:`ConfigError` naming the file and layer."""
        task = dict(self.task, **task_params)
        try:
            return RunConfig.from_mapping({
                "seed": seed, "budget_evaluations": self.budget_evaluations,
                "trials_per_policy": self.trials_per_policy, "description": f"layer {self.name}: {self.text['h']}",
                "task": task, "optimiser": dict(self.optimiser), "space": dict(self.space)})
        except ConfigError as e:
            raise ConfigError(f"{source}: [layers.{self.name}] {e}") from e


@dataclass(frozen=True)
class GaitSource:
    """Where gait ``key``'s h1 comes from: an L1 run (``from_gait`` empty; ``seed`` None derives
    it from the run seed) or a gait file (``from_gait``: a shipped name or an absolute path)."""

    key: str
    from_gait: str = ""
    seed: int | None = None


@dataclass(frozen=True)
class EvaluationPlan:
    """Seed 000's evaluation (module docstring): trials per evaluation, trials per cell, repeats
    for the t-test, the gaits with a Fig 4 curve, the best-policy rule and the transfer."""

    trials: int = 100
    chunk_trials: int = 10
    repeats: int = 5
    curve_gaits: tuple[str, ...] = ()
    best: str = "curve"
    transfer_from: str = ""
    transfer_to: tuple[str, ...] = ()

    @property
    def chunks(self) -> int:
        return self.trials // self.chunk_trials


@dataclass(frozen=True)
class Experiment:
    """A layered experiment (module docstring). Build with :func:`load_experiment` or
    :meth:`from_mapping`; :meth:`to_json` is what ``experiment.json`` keeps."""

    name: str
    description: str
    seed: int
    gaits: tuple[GaitSource, ...]
    l1: Layer
    l2: Layer
    iterations: int
    evaluation: EvaluationPlan
    initial_gait: str
    source: str = "<experiment>"

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any], source: str = "<experiment>",
                     base_dir: Path | None = None) -> Experiment:
        """Validate a parsed experiment file; every error names ``source``, the key and the value."""
        from runtime.motion import GAITS_DIR

        _check_keys(data, _TOP_KEYS, source, "")
        if data.get("kind") != KIND:
            raise ConfigError(f"{_where(source, 'kind', data.get('kind'))}: must be {KIND!r}")
        seed = _int(data, "seed", 0, 0, source, "")
        for k in ("name", "description"):
            if not isinstance(data.get(k, ""), str):
                raise ConfigError(f"{_where(source, k, data[k])}: must be text")
        layers = _table(data, "layers", source, "")
        _check_keys(layers, {"L1", "L2"}, source, "layers.")
        if set(layers) != {"L1", "L2"}:
            raise ConfigError(f"{source}: [layers] = {sorted(layers)!r}: needs [layers.L1] and [layers.L2]")
        raw1, raw2 = _table(layers, "L1", source, "layers."), _table(layers, "L2", source, "layers.")
        _check_keys(raw1, _L1_KEYS, source, "layers.L1.")
        _check_keys(raw2, _L2_KEYS, source, "layers.L2.")

        def gait_file(name: str, key: str) -> str:
            if not isinstance(name, str) or not name:
                raise ConfigError(f"{_where(source, key, name)}: must name a gait (shipped name or .toml path)")
            p = Path(name)
            if not p.suffix:
                if not (GAITS_DIR / f"{name}.toml").is_file():
                    shipped = ", ".join(sorted(q.stem for q in GAITS_DIR.glob("*.toml")))
                    raise ConfigError(f"{_where(source, key, name)}: not a shipped gait; shipped: {shipped}")
                return name
            if not p.is_absolute() and base_dir is not None:
                p = base_dir / p
            if not p.is_file():
                raise ConfigError(f"{_where(source, key, name)}: no such gait file ({p})")
            return str(p.resolve())

        initial_gait = gait_file(raw1.get("initial_gait", FIG7_INITIAL), "layers.L1.initial_gait")
        raw_gaits = _table(raw1, "gaits", source, "layers.L1.")
        if not raw_gaits:
            raise ConfigError(f"{source}: [layers.L1.gaits] is empty: name at least one gait, e.g. [layers.L1.gaits.a]")
        gaits = []
        for key, g in raw_gaits.items():
            pre = f"layers.L1.gaits.{key}."
            if not key.isidentifier():
                raise ConfigError(f"{_where(source, 'layers.L1.gaits', key)}: a gait key must be an identifier")
            if not isinstance(g, Mapping):
                raise ConfigError(f"{_where(source, pre[:-1], g)}: must be a table")
            _check_keys(g, _GAIT_KEYS, source, pre)
            fg = gait_file(g["from_gait"], pre + "from_gait") if "from_gait" in g else ""
            gseed = _int(g, "seed", 0, 0, source, pre) if "seed" in g else None
            if fg and gseed is not None:
                raise ConfigError(f"{_where(source, pre + 'seed', gseed)}: a gait taken from_gait is not learned")
            gaits.append(GaitSource(key, fg, gseed))
        keys = [g.key for g in gaits]

        def layer(name: str, raw: dict, budget: int, trials: int) -> Layer:
            pre = f"layers.{name}."
            task, opt = _table(raw, "task", source, pre), _table(raw, "optimiser", source, pre)
            if "name" not in task or "name" not in opt:
                raise ConfigError(f"{source}: [{pre}task] and [{pre}optimiser] each need a name")
            return Layer(name, _text(raw, source, pre), task, opt, _table(raw, "space", source, pre), trials, budget)

        l1 = layer("L1", raw1, _int(raw1, "budget_evaluations", 350, 1, source, "layers.L1."),
                   _int(raw1, "trials_per_policy", 1, 1, source, "layers.L1."))
        iterations = _int(raw2, "iterations", 8, 1, source, "layers.L2.")
        if iterations >= GROUP_INITIAL - GROUP_CURVE:
            raise ConfigError(f"{_where(source, 'layers.L2.iterations', iterations)}: must be < 900")
        opt2 = _table(raw2, "optimiser", source, "layers.L2.")
        if opt2.get("name") != "policy_gradient" or opt2.get("include_base") is not True:
            raise ConfigError(
                f"{_where(source, 'layers.L2.optimiser', opt2)}: Fig 4 evaluates each iteration's base policy, "
                f"so L2 must be policy_gradient with include_base = true (seed 000: the base is one of the t)")
        t = _int(opt2, "t", 15, 2, source, "layers.L2.optimiser.")
        l2 = layer("L2", raw2, iterations * t, 1)
        if "gait" in l2.task:
            raise ConfigError(f"{_where(source, 'layers.L2.task.gait', l2.task['gait'])}: L2 walks on each gait's "
                              f"h1 (seed 000 T2: 'the learned walk (h1) is used'); set gaits in [layers.L1.gaits]")

        ev = _table(data, "evaluation", source, "")
        _check_keys(ev, _EVAL_KEYS, source, "evaluation.")
        trials = _int(ev, "trials", 100, 1, source, "evaluation.")
        chunk = _int(ev, "chunk_trials", min(10, trials), 1, source, "evaluation.")
        if trials % chunk:
            raise ConfigError(f"{_where(source, 'evaluation.chunk_trials', chunk)}: must divide evaluation.trials "
                              f"= {trials}")
        repeats = _int(ev, "repeats", 5, 2, source, "evaluation.")
        if repeats >= GROUP_LEARNED - GROUP_INITIAL:
            raise ConfigError(f"{_where(source, 'evaluation.repeats', repeats)}: must be < 1000")

        def gait_list(key: str, default: list[str]) -> tuple[str, ...]:
            v = ev.get(key, default)
            if not isinstance(v, list) or any(g not in keys for g in v):
                raise ConfigError(f"{_where(source, 'evaluation.' + key, v)}: must list gaits of "
                                  f"[layers.L1.gaits] ({', '.join(keys)})")
            return tuple(v)

        best = ev.get("best", "curve")
        if best not in ("curve", "final"):
            raise ConfigError(f"{_where(source, 'evaluation.best', best)}: valid: curve, final")
        tf = ev.get("transfer_from", "")
        if tf and tf not in keys:
            raise ConfigError(f"{_where(source, 'evaluation.transfer_from', tf)}: not a gait of [layers.L1.gaits] "
                              f"({', '.join(keys)})")
        tt = gait_list("transfer_to", [k for k in keys if k != tf] if tf else [])
        if tt and not tf:
            raise ConfigError(f"{_where(source, 'evaluation.transfer_to', list(tt))}: needs evaluation.transfer_from")
        if tf in tt:
            raise ConfigError(f"{_where(source, 'evaluation.transfer_to', list(tt))}: lists transfer_from itself")
        plan = EvaluationPlan(trials, chunk, repeats, gait_list("curve_gaits", keys[:1]), best, tf, tt)
        exp = cls(str(data.get("name", "layered")), str(data.get("description", "")), seed, tuple(gaits), l1, l2,
                  iterations, plan, initial_gait, source)
        # Fail now, not hours in: both layers' learner configurations must be valid.
        exp.l1_config(gaits[0])
        exp.l2_config(gaits[0], FIG7_INITIAL)
        return exp

    # --- the learner runs ------------------------------------------------------------------------
    def l1_config(self, gait: GaitSource) -> RunConfig:
        """The L1 run of ``gait``: its task from :attr:`initial_gait` (the gait file's policy)."""
        from lab.experiments.tasks import gait_policy
        from runtime.motion import load_gait

        seed = gait.seed if gait.seed is not None else derived_seed(self.seed, "l1", gait.key)
        space = dict(self.l1.space)
        space.setdefault("initial", gait_policy(load_gait(_gait_path(self.initial_gait))))
        return dataclasses.replace(self.l1, space=space).run_config(seed, self.source)

    def l2_config(self, gait: GaitSource, h1: str) -> RunConfig:
        """The L2 run of ``gait`` walking on ``h1`` (a shipped name or a gait file path)."""
        return self.l2.run_config(derived_seed(self.seed, "l2", gait.key), self.source, gait=h1)

    def eval_task(self, h1: str) -> TaskSpec:
        """The task of one evaluation cell on gait ``h1``: L2's task with ``chunk_trials`` trials."""
        params = {k: v for k, v in self.l2.task.items() if k != "name"}
        params.update(trials=self.evaluation.chunk_trials, gait=h1)
        return TaskSpec(str(self.l2.task["name"]), params)

    def initial_policy(self) -> dict[str, float]:
        """L2's initial policy (the space with this experiment's overrides)."""
        space = self.l2_config(self.gaits[0], FIG7_INITIAL).resolved_space()
        return space.to_dict(space.initial)

    # --- identity --------------------------------------------------------------------------------
    def to_json(self) -> dict[str, Any]:
        """The experiment as data, with gait paths resolved; :meth:`from_mapping` reads it back."""
        l1 = {**self.l1.text, "task": dict(self.l1.task), "optimiser": dict(self.l1.optimiser),
              "budget_evaluations": self.l1.budget_evaluations, "trials_per_policy": self.l1.trials_per_policy,
              "initial_gait": self.initial_gait,
              "gaits": {g.key: ({"from_gait": g.from_gait} if g.from_gait else {})
                        | ({"seed": g.seed} if g.seed is not None else {}) for g in self.gaits}}
        if self.l1.space:
            l1["space"] = dict(self.l1.space)
        l2 = {**self.l2.text, "task": dict(self.l2.task), "optimiser": dict(self.l2.optimiser),
              "space": dict(self.l2.space), "iterations": self.iterations}
        e = self.evaluation
        ev = {"trials": e.trials, "chunk_trials": e.chunk_trials, "repeats": e.repeats,
              "curve_gaits": list(e.curve_gaits), "best": e.best, "transfer_to": list(e.transfer_to)}
        if e.transfer_from:
            ev["transfer_from"] = e.transfer_from
        return {"kind": KIND, "name": self.name, "description": self.description, "seed": self.seed,
                "layers": {"L1": l1, "L2": l2}, "evaluation": ev}

    def experiment_id(self) -> str:
        """A digest of :meth:`to_json`."""
        blob = json.dumps(self.to_json(), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(blob.encode()).hexdigest()[:16]

    def with_seed(self, seed: int) -> Experiment:
        """This experiment with another run seed (``dataclasses.replace``: nothing else depends
        on it until a stage derives its seed); raises ``ConfigError`` for a seed that is not an
        integer ≥ 0."""
        return dataclasses.replace(self, seed=_int({"seed": seed}, "seed", 0, 0, self.source, "--seed "))


def _gait_path(name: str) -> Path:
    from runtime.motion import GAITS_DIR

    p = Path(name)
    return GAITS_DIR / f"{name}.toml" if not p.suffix else p


def load_experiment(path: str | Path) -> Experiment:
    """Read a layered experiment file; raises :class:`ConfigError` naming the file, key and value."""
    path = Path(path)
    data = read_toml(path, "experiment")
    return Experiment.from_mapping(data, str(path), path.parent)


def open_run(run_dir: str | Path) -> Experiment:
    """The experiment of the layered run in ``run_dir`` (its ``experiment.json``)."""
    path = Path(run_dir) / "experiment.json"
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
        data, exp_id = doc["experiment"], doc["id"]
        if doc.get("format") != EXPERIMENT_FORMAT:
            raise KeyError("format")
    except (OSError, ValueError, KeyError, TypeError) as e:
        raise ConfigError(f"{path}: not a readable layered run ({e})") from e
    exp = Experiment.from_mapping(data, str(path))
    if exp.experiment_id() != exp_id:
        raise ConfigError(f"{path}: id = {exp_id!r} does not match its experiment ({exp.experiment_id()}): edited?")
    return exp
