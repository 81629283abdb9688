"""The shipped scenarios and experiments, and finding one by name.

They are package data of ``lab`` (``lab/scenarios/*.toml``, ``lab/experiments/*.toml``), so an
installed ers7 has them; the source tree's top-level ``scenarios/`` and ``experiments/`` are
links to the same folders, so the paths the docs use (``scenarios/posture.toml``) work from a
checkout.  A command that takes a scenario or an experiment takes a path or a shipped name
(``ers7 run posture``, ``ers7 learn chin-pinch-short``); ``ers7 run --list`` lists them.

>>> resolve_scenario("posture").name
'posture.toml'
>>> resolve_scenario("no-such")
Traceback (most recent call last):
...
ers7.errors.ConfigError: scenario 'no-such': no such file, and not a shipped scenario; shipped: acquire, acquire-one, gait-trial, posture, stable-gait, steer, steer-ball, walk (ers7 run --list)
"""

from __future__ import annotations

import tomllib
from pathlib import Path

from ers7.errors import ConfigError

SCENARIOS_DIR = Path(__file__).resolve().parent / "scenarios"
EXPERIMENTS_DIR = Path(__file__).resolve().parent / "experiments"


def _shipped(folder: Path) -> list[str]:
    return sorted(p.stem for p in folder.glob("*.toml"))


def _resolve(kind: str, folder: Path, given: str | Path, listing: str) -> Path:
    p = Path(given)
    if p.is_file():
        return p
    name = p.name[:-5] if p.name.endswith(".toml") else p.name
    if p.parent == Path(".") and (folder / f"{name}.toml").is_file():
        return folder / f"{name}.toml"
    if not p.exists() and (folder / f"{name}.toml").is_file():
        # a path from inside the checkout given elsewhere (scenarios/walk.toml): name the shipped file
        raise ConfigError(f"{kind} {str(given)!r} does not exist here; the shipped {kind} of that name is "
                          f"{name!r} (give it by name, or as {str(folder / (name + '.toml'))!r})")
    if p.suffix or p.parent != Path(".") or p.exists():
        return p  # a path: its reader says what is wrong with it (missing, a folder, unreadable)
    raise ConfigError(f"{kind} {str(given)!r}: no such file, and not a shipped {kind}; shipped: "
                      f"{', '.join(_shipped(folder))} ({listing})")


def resolve_scenario(given: str | Path) -> Path:
    """The scenario file for a path or a shipped scenario's name (with or without ``.toml``);
    raises :class:`ConfigError` listing the shipped ones."""
    return _resolve("scenario", SCENARIOS_DIR, given, "ers7 run --list")


def resolve_experiment(given: str | Path) -> Path:
    """The experiment file for a path or a shipped experiment's name; raises :class:`ConfigError`."""
    return _resolve("experiment", EXPERIMENTS_DIR, given, "ers7 learn --list")


def describe(folder: Path) -> list[tuple[str, str]]:
    """(name, one-line description) of every shipped file in ``folder``: the ``[scenario]``
    table's, or the experiment's ``description``, or its first comment line."""
    out = []
    for p in sorted(folder.glob("*.toml"), key=lambda q: q.stem):
        text = p.read_text(encoding="utf-8")
        try:
            doc = tomllib.loads(text)
        except tomllib.TOMLDecodeError:
            doc = {}
        desc = (doc.get("scenario") or {}).get("description") or doc.get("description") or \
            (doc.get("experiment") or {}).get("description")
        if not desc:
            comments = [ln.lstrip("# ").strip() for ln in text.splitlines() if ln.startswith("#")]
            desc = comments[0] if comments else ""
        out.append((p.stem, " ".join(str(desc).split())))
    return out


def scenario_list_text() -> str:
    """``ers7 run --list``: the shipped scenarios, one a line."""
    rows = describe(SCENARIOS_DIR)
    w = max(len(n) for n, _ in rows)
    return "\n".join(f"{n:<{w}}  {d}" for n, d in rows)
