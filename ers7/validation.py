"""One way of checking configuration values: typed, finite, inside its bounds, named in the error.

Every value object checks itself on construction with :func:`check_number` (one value) or
:func:`check_fields` (several fields of a dataclass with the same bounds).  A bad value raises
:class:`~ers7.errors.ConfigError` (also a ``ValueError``) naming ``Owner.field = value`` and the
bound it broke; ``bool`` is refused where a number is asked for (``True`` is not 1 s), a string
where a bool is (``"no"`` is not false), a float where an integer is (1.7 is not truncated).

Files (scenario, gait and experiment TOML) are read with :func:`read_toml` and checked table by
table against small declarative specs (:class:`Number`, :class:`Integer`, :class:`Bool`,
:class:`Text`, :class:`Table`, :class:`Items` given to :func:`check_table`), with the owner a
:class:`Where` -- file and table -- so the one-line message reads
``FILE: [table] key = value: must be ...``.  Value objects built from a file's values are built
inside :func:`located`, which puts the file and table in front of their own messages.

Why hand-written and not pydantic: the checks are few (numbers with bounds, bools, names, tables
with known keys), pydantic is not a dependency and would add a compiled one to every robot
process, its strict mode still needs per-field bounds written out, and its messages are several
lines where the house rule is one line naming file, key and value (``docs/scenarios.md``).

>>> check_number("BallFilterParams", "lost_after_s", 2.0, lo=0.0, lo_open=True)
2.0
>>> check_number("BallFilterParams", "lost_after_s", float("nan"), lo=0.0, lo_open=True)
Traceback (most recent call last):
...
ers7.errors.ConfigError: BallFilterParams.lost_after_s = nan: must be a finite number > 0
>>> check_table(Where("walk.toml", "walk"), None, {"speed_fraction": 1e9}, {"speed_fraction": Number(-1, 1)})
Traceback (most recent call last):
...
ers7.errors.ConfigError: walk.toml: [walk] speed_fraction = 1000000000.0: must be a finite number in [-1, 1]
"""

from __future__ import annotations

import argparse
import math
import tomllib
from collections.abc import Iterable, Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ers7.errors import ConfigError

__all__ = ["check_number", "check_fields", "check_integer", "check_bool", "check_text", "check_keys",
           "check_table", "check_output_path", "read_toml", "located", "Where", "Number", "Integer", "Bool",
           "Text", "Table", "Items"]


@dataclass(frozen=True)
class Where:
    """Where values were read: a ``file`` and its TOML ``table`` (dotted; ``""`` for the top level).

    >>> Where("s.toml", "world").sub("robot").key("x_mm")
    's.toml: [world.robot] x_mm'
    """

    file: str
    table: str = ""

    def __str__(self) -> str:
        return f"{self.file}: [{self.table}]" if self.table else f"{self.file}:"

    def key(self, name: str) -> str:
        return f"{self} {name}"

    def sub(self, table: str) -> "Where":
        return Where(self.file, f"{self.table}.{table}" if self.table else table)


def _label(owner: str | Where, name: str) -> str:
    return owner.key(name) if isinstance(owner, Where) else f"{owner}.{name}"


def _fail(owner: str | Where, name: str, value, rule: str) -> ConfigError:
    return ConfigError(f"{_label(owner, name)} = {value!r}: {rule}", key=name, value=value, rule=rule)


def _bounds_text(lo: float, hi: float, lo_open: bool, hi_open: bool) -> str:
    has_lo, has_hi = lo > -math.inf, hi < math.inf
    if has_lo and has_hi:
        return f"in {'(' if lo_open else '['}{lo:g}, {hi:g}{')' if hi_open else ']'}"
    if has_lo:
        return f"{'>' if lo_open else '>='} {lo:g}"
    if has_hi:
        return f"{'<' if hi_open else '<='} {hi:g}"
    return ""


def check_number(owner: str | Where, name: str, value, *, lo: float = -math.inf, hi: float = math.inf,
                 lo_open: bool = False, hi_open: bool = False) -> float:
    """``value`` as a float if it is a finite real number within the bounds; raises ``ConfigError``."""
    if type(value) is float and math.isfinite(value) and (value > lo if lo_open else value >= lo) and (
            value < hi if hi_open else value <= hi):
        return value  # the common case, decided without the general path's conversions (motion requests, each buffer)
    ok = not isinstance(value, bool) and isinstance(value, (int, float)) and math.isfinite(value)
    if ok:
        v = float(value)
        ok = (v > lo if lo_open else v >= lo) and (v < hi if hi_open else v <= hi)
    if not ok:
        bounds = _bounds_text(lo, hi, lo_open, hi_open)
        raise _fail(owner, name, value, f"must be a finite number{' ' + bounds if bounds else ''}")
    return float(value)


def check_integer(owner: str | Where, name: str, value, *, lo: int | None = None, hi: int | None = None) -> int:
    """``value`` if it is an ``int`` (not a ``bool``, not a float) within ``[lo, hi]``; raises ``ConfigError``."""
    ok = isinstance(value, int) and not isinstance(value, bool)
    if ok and lo is not None:
        ok = value >= lo
    if ok and hi is not None:
        ok = value <= hi
    if not ok:
        bounds = (f"in [{lo}, {hi}]" if lo is not None and hi is not None
                  else f">= {lo}" if lo is not None else f"<= {hi}" if hi is not None else "")
        raise _fail(owner, name, value, f"must be an integer{' ' + bounds if bounds else ''}")
    return value


def check_bool(owner: str | Where, name: str, value) -> bool:
    """``value`` if it is a ``bool`` (``"no"``, 0 and 1 are not); raises ``ConfigError``."""
    if not isinstance(value, bool):
        raise _fail(owner, name, value, "must be true or false")
    return value


def check_text(owner: str | Where, name: str, value, *, choices: Iterable[str] = (), empty: bool = False) -> str:
    """``value`` if it is a string, non-empty unless ``empty``, one of ``choices`` when given;
    raises ``ConfigError``."""
    choices = tuple(choices)
    if choices:
        if not (isinstance(value, str) and value in choices):
            raise _fail(owner, name, value, f"must be one of: {', '.join(choices)}")
    elif not (isinstance(value, str) and (value or empty)):
        raise _fail(owner, name, value, "must be a string" if empty else "must be a non-empty string")
    return value


def check_keys(owner: str | Where, table: Mapping[str, Any], allowed: Iterable[str]) -> None:
    """Refuse the first key of ``table`` not in ``allowed`` (sorted), naming it, its value and the valid ones."""
    allowed = set(allowed)
    unknown = sorted(set(table) - allowed)
    if unknown:
        k = unknown[0]
        raise _fail(owner, k, table[k], f"unknown key; valid keys: {', '.join(sorted(allowed)) or 'none'}")


# --- declarative specs, for whole tables ---------------------------------------------------------


@dataclass(frozen=True)
class Number:
    """A finite number in ``[lo, hi]`` (open ends with ``lo_open`` / ``hi_open``)."""

    lo: float = -math.inf
    hi: float = math.inf
    lo_open: bool = False
    hi_open: bool = False

    def check(self, owner, name, value):
        check_number(owner, name, value, lo=self.lo, hi=self.hi, lo_open=self.lo_open, hi_open=self.hi_open)
        return value


@dataclass(frozen=True)
class Integer:
    """An ``int`` in ``[lo, hi]`` (a float or bool is refused, never truncated)."""

    lo: int | None = None
    hi: int | None = None

    def check(self, owner, name, value):
        return check_integer(owner, name, value, lo=self.lo, hi=self.hi)


@dataclass(frozen=True)
class Bool:
    """``true`` or ``false``."""

    def check(self, owner, name, value):
        return check_bool(owner, name, value)


@dataclass(frozen=True)
class Text:
    """A string, non-empty unless ``empty``, one of ``choices`` when given."""

    choices: tuple[str, ...] = ()
    empty: bool = False

    def check(self, owner, name, value):
        return check_text(owner, name, value, choices=self.choices, empty=self.empty)


@dataclass(frozen=True)
class Table:
    """A TOML table whose keys are ``fields`` (``None``: any keys, unchecked), ``required`` among them."""

    fields: Mapping[str, Any] | None = None
    required: tuple[str, ...] = ()

    def check(self, owner, name, value):
        where = owner.sub(name) if isinstance(owner, Where) else f"{owner}.{name}"
        if not isinstance(value, dict):
            raise _fail(owner, name, value, "must be a table")
        return check_table(where, None, value, self.fields, required=self.required)


@dataclass(frozen=True)
class Items:
    """A list of ``length`` items (any length when None), each checked by ``item``."""

    item: Any
    length: int | None = None
    min_length: int = 0
    what: str = "a list"

    def check(self, owner, name, value):
        if not isinstance(value, list) or (self.length is not None and len(value) != self.length) \
                or len(value) < self.min_length:
            raise _fail(owner, name, value, f"must be {self.what}")
        for i, v in enumerate(value):
            self.item.check(owner, f"{name}[{i}]", v)
        return value


def check_table(owner: str | Where, name: str | None, value, fields: Mapping[str, Any] | None = None, *,
                required: Iterable[str] = ()) -> dict:
    """``value`` if it is a table (``dict``) whose keys are among ``fields`` (refused by name
    otherwise), with each present key checked by its spec and every ``required`` key present;
    ``name`` is the table's key in ``owner`` (None: ``owner`` is the table itself).

    Values come back as they were read (an int stays an int), so checking changes no behaviour.
    Raises ``ConfigError`` for the first bad key, in the file's order.
    """
    if name is not None:
        return Table(fields, tuple(required)).check(owner, name, value)
    if not isinstance(value, dict):
        raise ConfigError(f"{owner} = {value!r}: must be a table", value=value, rule="must be a table")
    if fields is None:
        return value
    check_keys(owner, value, fields)
    for k in required:
        if k not in value:
            raise ConfigError(f"{owner}: {k} is missing (required)", key=k, rule="required")
    for k, v in value.items():
        fields[k].check(owner, k, v)
    return value


def check_fields(obj, names: Iterable[str], **bounds) -> None:
    """:func:`check_number` on each named attribute of ``obj``, owner ``type(obj).__name__``.

    >>> from dataclasses import dataclass
    >>> @dataclass(frozen=True)
    ... class Hold:
    ...     force_n: float = 0.3
    ...     def __post_init__(self):
    ...         check_fields(self, ("force_n",), lo=0.0, lo_open=True)
    >>> Hold(force_n=-1.0)
    Traceback (most recent call last):
    ...
    ers7.errors.ConfigError: Hold.force_n = -1.0: must be a finite number > 0
    """
    owner = type(obj).__name__
    for name in names:
        check_number(owner, name, getattr(obj, name), **bounds)


@contextmanager
def located(where: Where) -> Iterator[None]:
    """Re-raise a ``ConfigError`` of a value object built inside with ``where`` (file and table) in
    front: ``FILE: [table] key = value: rule`` when the check named its key, else the message."""
    try:
        yield
    except ConfigError as e:
        if e.key is not None and e.rule is not None and not str(e).startswith(where.file):
            raise ConfigError(f"{where.key(e.key)} = {e.value!r}: {e.rule}", key=e.key, value=e.value,
                              rule=e.rule) from e
        if str(e).startswith(where.file):
            raise
        raise ConfigError(f"{where} {e}") from e


def check_output_path(what: str, path: str | Path, *, folder: bool = False) -> Path:
    """``path`` as a ``Path`` if a file (``folder``: a folder) can be written there, checked before
    a run rather than after it: refused, with ``what`` (e.g. ``--record``) and the path, when it is
    a folder (a file), a device, pipe or socket, a symlink loop (the path or a folder on its way),
    when a file stands where a folder is needed (``x.txt/run.log``), or when its nearest existing
    folder refuses a new file (``/proc``, no permission; tried with an exclusive temporary file,
    removed at once).  Raises ``ConfigError``.  Writers then write atomically
    (:mod:`ers7.files`)."""
    import errno
    import os
    import stat
    import tempfile

    p = Path(path)
    for q in (*reversed(p.parents), p):  # a symlink loop anywhere on the way: exists() just says False
        try:
            os.stat(q)
        except OSError as e:
            if e.errno == errno.ELOOP:
                raise ConfigError(f"{what} {str(p)!r}: {str(q)!r} is a symlink loop") from None
            if e.errno == errno.ENOTDIR:
                continue  # a file where a folder is needed: said below
    if p.exists() and p.is_dir() != folder:
        raise ConfigError(f"{what} {str(p)!r}: is {'not a folder' if folder else 'a folder'}")
    if p.exists() and not folder and not stat.S_ISREG(os.stat(p).st_mode):
        raise ConfigError(f"{what} {str(p)!r}: is not a regular file (a device, a pipe or a socket)")
    anc = p if folder else p.parent
    while not anc.exists() and anc != anc.parent:
        anc = anc.parent
    if not anc.is_dir():
        raise ConfigError(f"{what} {str(p)!r}: {str(anc)!r} is a file, not a folder")
    try:
        fd, tmp = tempfile.mkstemp(dir=anc, prefix=".ers7-probe-")
    except OSError as e:
        raise ConfigError(f"{what} {str(p)!r}: cannot write in {str(anc)!r} ({e.strerror or e})") from None
    os.close(fd)
    os.unlink(tmp)
    return p


def read_toml(path: str | Path, what: str = "file") -> dict:
    """The TOML document in ``path``; raises ``ConfigError`` naming the file for a missing or
    unreadable file (a folder, no permission), bytes that are not UTF-8, or invalid TOML."""
    p = Path(path)
    try:
        blob = p.read_bytes()
    except FileNotFoundError:
        raise ConfigError(f"{what} {str(p)!r} does not exist") from None
    except OSError as e:
        raise ConfigError(f"{what} {str(p)!r}: cannot read it ({e.strerror or e})") from e
    try:
        text = blob.decode("utf-8")
    except UnicodeDecodeError as e:
        line = blob[:e.start].count(b"\n") + 1
        raise ConfigError(f"{what} {str(p)!r}: line {line}: byte {blob[e.start]:#04x} at offset {e.start} "
                          f"is not UTF-8 (TOML files are UTF-8)") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise ConfigError(f"{what} {str(p)!r} is not valid TOML: {e}") from e


# --- argparse types (every command line: ``ers7``, ``python -m learner``) --------------------
# Each raises ``argparse.ArgumentTypeError``, which the parsers print as one line and exit 2 on.
#
# >>> count("7"), robots("2"), seconds("0.5"), finite_nonnegative("0")
# (7, 2, 0.5, 0.0)

#: the largest count or seed a flag takes: a 64-bit signed integer (numpy, C and the bus all stop there)
MAX_COUNT = 2**63 - 1
#: the most simulated robots (processes) a flag asks for: far past any host's cores, short of the
#: limits a huge number meets first (a C int in multiprocessing, the file descriptors of a pool)
MAX_ROBOTS = 256


def count(text: str) -> int:
    """An integer 0 … 2**63 − 1 (a seed, a count)."""
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if v < 0:
        raise argparse.ArgumentTypeError(f"{text!r} must be >= 0")
    if v > MAX_COUNT:
        raise argparse.ArgumentTypeError(f"{text!r} is too large (at most 2**63 - 1)")
    return v


def positive_count(text: str) -> int:
    """An integer 1 … 2**63 − 1."""
    v = count(text)
    if v < 1:
        raise argparse.ArgumentTypeError(f"{text!r} must be >= 1")
    return v


def robots(text: str) -> int:
    """How many simulated robots (processes), 1 … :data:`MAX_ROBOTS`."""
    v = positive_count(text)
    if v > MAX_ROBOTS:
        raise argparse.ArgumentTypeError(f"{text!r}: at most {MAX_ROBOTS} robots")
    return v


def _finite(text: str, what: str, positive: bool) -> float:
    """A finite number, > 0 (``positive``) or >= 0; ``what`` names it in the message."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a {what}") from None
    if not (math.isfinite(v) and (v > 0 if positive else v >= 0)):
        raise argparse.ArgumentTypeError(f"{text!r} must be a finite {what} {'>' if positive else '>='} 0")
    return v


def seconds(text: str) -> float:
    """A finite number of seconds > 0 (``nan`` would wait for ever)."""
    return _finite(text, "number of seconds", positive=True)


def finite_nonnegative(text: str) -> float:
    """A finite number >= 0 (a noise level, a scale)."""
    return _finite(text, "number", positive=False)
