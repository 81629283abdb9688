"""``ers7 vision ...``: colour-table tools.  Wire with ``add_vision_command(subparsers)``.

``ers7 vision calibrate FRAMES.npz [...] --out TABLE.ctab`` builds a table from labelled frames
(:mod:`vision.calibrate`); ``ers7 vision check TABLE.ctab`` loads one and prints its classes
(a bad file is refused with the reason); ``python -m vision calibrate|check ...`` is the same.
"""

from __future__ import annotations

import argparse
import sys

from .colour_table import ColourTable, ColourTableError


def cmd_calibrate(a) -> int:
    from .calibrate import build_table, load_labelled

    def frames():
        for p in a.frames:
            yield from load_labelled(p)
    try:
        table = build_table(frames(), bits=tuple(a.bits), sigma_cells=a.sigma)
    except (ColourTableError, ValueError) as e:
        print(f"ers7 vision calibrate: {e}", file=sys.stderr)
        return 2
    table.save(a.out)
    print(f"wrote {a.out}: {len(table.classes)} classes, {table.bits} bits")
    return 0


def cmd_check(a) -> int:
    try:
        t = ColourTable.load(a.table)
    except ColourTableError as e:
        print(f"ers7 vision check: {e}", file=sys.stderr)
        return 2
    counts = {c: int((t.table == i).sum()) for i, c in enumerate(t.classes)}
    print(f"{a.table}: bits {t.bits}; cells per class {counts}")
    return 0


def _add_subcommands(p: argparse.ArgumentParser) -> None:
    sub = p.add_subparsers(dest="vision_command", required=True)
    q = sub.add_parser("calibrate", help="build a colour table from labelled frames (.npz)")
    q.add_argument("frames", nargs="+", help=".npz files with yuv, labels, classes")
    q.add_argument("--out", required=True)
    q.add_argument("--bits", type=int, nargs=3, default=[6, 6, 6], metavar=("Y", "U", "V"))
    q.add_argument("--sigma", type=float, default=1.0, help="vote smoothing, in table cells")
    q.set_defaults(func=cmd_calibrate)
    q = sub.add_parser("check", help="load a colour table and summarise it")
    q.add_argument("table")
    q.set_defaults(func=cmd_check)


def add_vision_command(subparsers) -> None:
    """``ers7 vision calibrate|check``."""
    _add_subcommands(subparsers.add_parser("vision", help="colour tables: calibrate, check"))


def main(argv=None) -> int:
    """``python -m vision calibrate|check``: the same commands, with their own usage lines."""
    ap = argparse.ArgumentParser(prog="python -m vision", description="ers7 colour tables: calibrate, check")
    _add_subcommands(ap)
    a = ap.parse_args(argv if argv is not None else sys.argv[1:])
    return a.func(a)
