"""``ers7 vision ...``: colour-table tools.  Wire with ``add_vision_command(subparsers)``.

``ers7 vision calibrate FRAMES.npz [...] --out TABLE.ctab`` builds a table from labelled frames
(:mod:`vision.calibrate`); ``ers7 vision calibrate --render N [--unit U] --out TABLE.ctab``
builds it from N frames the simulator renders for one robot (the renderer is handed in by the
caller, ``lab/cli``, since vision does not import the simulator); ``ers7 vision check
TABLE.ctab`` loads one and prints its classes (a bad file is refused with the reason);
``python -m vision calibrate|check ...`` is the same, without ``--render``.
"""

from __future__ import annotations

import argparse
import sys

from .colour_table import ColourTable, ColourTableError


def cmd_calibrate(a) -> int:
    from .calibrate import build_table, load_labelled

    render = getattr(a, "render_frames", None)
    if bool(a.frames) == bool(getattr(a, "render", None)):
        print("ers7 vision calibrate: give labelled-frame files or --render N (one of the two)", file=sys.stderr)
        return 2

    def frames():
        if a.frames:
            for p in a.frames:
                yield from load_labelled(p)
        else:
            yield from render(a.render, unit=a.unit, error_scale=a.error_scale, seed=a.seed)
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


def integer_at_least(lo: int):
    """An argparse type: an integer >= ``lo``, or a usage error naming the text."""
    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
        if v < lo:
            raise argparse.ArgumentTypeError(f"{text!r} must be >= {lo}")
        return v
    return parse


def _add_subcommands(p: argparse.ArgumentParser, render_frames=None) -> None:
    sub = p.add_subparsers(dest="vision_command", required=True)
    q = sub.add_parser("calibrate", help="build a colour table from labelled frames (.npz or rendered)")
    q.add_argument("frames", nargs="*", help=".npz files with yuv, labels, classes")
    if render_frames is not None:
        integer = integer_at_least

        def scale(text: str) -> float:
            try:
                v = float(text)
            except ValueError:
                raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
            if not 0.0 <= v <= 5.0:
                raise argparse.ArgumentTypeError(f"{text!r} must be in [0, 5]")
            return v

        q.add_argument("--render", type=integer(1), default=None, metavar="N",
                       help="render N labelled frames (half walking) of one robot's camera instead")
        q.add_argument("--unit", type=integer(0), default=None, help="the robot rendered (default: the calibration robot, 0)")
        q.add_argument("--error-scale", type=scale, default=None,
                       help="its camera's error scale (default: the simulator's fitted scale)")
        q.add_argument("--seed", type=integer(0), default=0, help="the rendering run's seed (poses, light)")
        q.set_defaults(render_frames=render_frames)
    q.add_argument("--out", required=True)
    q.add_argument("--bits", type=int, nargs=3, default=[6, 6, 6], metavar=("Y", "U", "V"))
    q.add_argument("--sigma", type=float, default=1.0, help="vote smoothing, in table cells")
    q.set_defaults(func=cmd_calibrate)
    q = sub.add_parser("check", help="load a colour table and summarise it")
    q.add_argument("table")
    q.set_defaults(func=cmd_check)


def add_vision_command(subparsers, render_frames=None) -> None:
    """``ers7 vision calibrate|check``.  ``render_frames(n, unit=, error_scale=, seed=)``, if
    given, yields rendered (yuv, labels) pairs for ``calibrate --render`` (the caller imports
    the simulator; vision does not)."""
    _add_subcommands(subparsers.add_parser("vision", help="colour tables: calibrate, check"), render_frames)


def main(argv=None) -> int:
    """``python -m vision calibrate|check``: the same commands, with their own usage lines."""
    ap = argparse.ArgumentParser(prog="python -m vision", description="ers7 colour tables: calibrate, check")
    _add_subcommands(ap)
    a = ap.parse_args(argv if argv is not None else sys.argv[1:])
    return a.func(a)
