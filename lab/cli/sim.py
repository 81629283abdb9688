"""``ers7 run``, ``ers7 sim``, ``ers7 robot``, ``ers7 replay`` and ``ers7 bus``: running scenarios, whole
or one side at a time, replaying a recorded run, and the bus contract."""

from __future__ import annotations

from ers7.contract import DBC_PATH
from ers7.contract.bus import DEFAULT_BUS_URL
from ers7.errors import ConfigError
from ers7.validation import check_output_path
from lab.cli.common import BUS_HELP, count, emit, positive_count, seconds
from lab.media.replay import replay
from lab.paths import SCENARIOS_DIR, resolve_scenario, scenario_list_text
from lab.sim.kinds import get_kind
from lab.sim.progress import on_terminal
from lab.media.observers import media_observers
from lab.sim.run import exit_status, run_body, run_robot, run_scenario
from runtime.link import LINK_TIMEOUT_S

#: The shipped posture scenario: what ``ers7 sim`` and ``ers7 robot`` run when given none.
DEFAULT_SCENARIO = str(SCENARIOS_DIR / "posture.toml")


def cmd_run(a) -> int:
    if a.list:
        print(scenario_list_text())
        return 0
    if a.scenario is None:
        raise ConfigError("ers7 run needs a scenario: a TOML file or a shipped name (ers7 run --list)")
    a.scenario = resolve_scenario(a.scenario)
    # outputs are checked before the run, not found unwritable after minutes of it
    for flag in ("record", "video", "snapshot", "report"):
        if getattr(a, flag) is not None:
            check_output_path(f"--{flag}", getattr(a, flag))
    keep = media_observers(record=a.record, video=a.video, snapshot=a.snapshot)
    report = run_scenario(a.scenario, bus_url=a.bus, seed=a.seed, realtime=a.realtime, gait=a.gait,
                          progress=on_terminal(), observers=keep)
    if not a.json:  # the kind's one line first, then the whole report
        print(get_kind(report["kind"]).headline(report))
    emit(report, a.json, a.report)
    return 0 if report.get("finished", True) else 1


def cmd_sim(a) -> int:
    if a.report is not None:
        check_output_path("--report", a.report)
    a.scenario = resolve_scenario(a.scenario)
    report = run_body(bus_url=a.bus, scenario=a.scenario, seed=a.seed, realtime=a.realtime,
                      max_ticks=a.ticks, wait_s=a.wait_s,
                      lockstep_timeout_s=a.lockstep_timeout_s)
    emit(report, a.json, a.report)
    return exit_status(report)  # 3: the runtime ended the run before its time


def cmd_robot(a) -> int:
    if a.report is not None:
        check_output_path("--report", a.report)
    a.scenario = resolve_scenario(a.scenario)
    report = run_robot(bus_url=a.bus, scenario=a.scenario, max_wall_s=a.max_wall_s, gait=a.gait,
                       link_timeout_s=a.link_timeout_s)
    emit(report, a.json, a.report)
    return exit_status(report)  # 3: the body ended the run before the runtime's job was done


def cmd_replay(a) -> int:
    if a.report is not None:
        check_output_path("--report", a.report)
    report = replay(a.log, scenario=a.scenario, gait=a.gait)
    emit(report, a.json, a.report)
    return 0 if report["reproduced"] else 1


def cmd_bus_dbc(a) -> int:
    print(DBC_PATH)
    return 0


def add_sim_commands(sub) -> None:
    """``run``, ``sim``, ``robot``, ``replay`` and ``bus`` on the ``ers7`` parser's subcommands."""
    p = sub.add_parser("run", help="run a scenario with body and runtime in this process")
    p.add_argument("scenario", nargs="?",
                   help="scenario TOML file or shipped name, e.g. scenarios/posture.toml or posture")
    p.add_argument("--list", action="store_true", help="list the shipped scenarios and exit")
    p.add_argument("--bus", default=DEFAULT_BUS_URL, help=BUS_HELP)
    p.add_argument("--seed", type=count, default=0, help="seed of every random generator (default 0)")
    p.add_argument("--realtime", action="store_true", help="tick on the wall clock instead of lockstep")
    p.add_argument("--record", metavar="FILE", help="write the bus traffic as a python-can log (.log, .asc, .blf)")
    p.add_argument("--gait", metavar="FILE", help="gait TOML (or shipped name) for walk scenarios")
    p.add_argument("--video", metavar="FILE", help="camera view beside a top-down field view (.mp4 or .gif)")
    p.add_argument("--snapshot", metavar="FILE.png", help="the last such picture as a PNG")
    p.add_argument("--json", action="store_true", help="print one JSON object on the last line")
    p.add_argument("--report", metavar="FILE", help="also write the report as indented JSON to FILE")
    p.set_defaults(func=cmd_run)

    p = sub.add_parser("sim", help="the body node (fieldsim) alone, e.g. over socketcan:vcan0")
    p.add_argument("--bus", default=DEFAULT_BUS_URL, help=BUS_HELP)
    p.add_argument("--scenario", default=DEFAULT_SCENARIO,
                   help="scenario TOML or shipped name for the world side (default: the shipped posture scenario)")
    p.add_argument("--seed", type=count, default=0)
    p.add_argument("--realtime", action="store_true")
    p.add_argument("--ticks", type=positive_count, help="stop after this many ticks (default: the scenario's limit)")
    p.add_argument("--wait-s", type=seconds, default=30.0, help="how long to wait for the runtime (s)")
    p.add_argument("--lockstep-timeout-s", type=seconds, default=2.0,
                   help="lockstep: wall seconds to wait for a buffer's BufferDone before counting its frames missing "
                        "(default 2; raise it on slow or emulated machines)")
    p.add_argument("--json", action="store_true")
    p.add_argument("--report", metavar="FILE", help="also write the report as indented JSON to FILE")
    p.set_defaults(func=cmd_sim)

    p = sub.add_parser("robot", help="the onboard runtime alone, serving a body over the bus")
    p.add_argument("--bus", default=DEFAULT_BUS_URL, help=BUS_HELP)
    p.add_argument("--scenario", default=DEFAULT_SCENARIO,
                   help="scenario TOML or shipped name for the robot side (default: the shipped posture scenario)")
    p.add_argument("--max-wall-s", type=seconds, default=None, help="give up after this many wall seconds")
    p.add_argument("--link-timeout-s", type=seconds, default=None, metavar="SECONDS",
                   help="wall seconds without a valid frame from the body before the link counts as lost "
                        f"(default {LINK_TIMEOUT_S}; raise it on slow or emulated machines)")
    p.add_argument("--gait", metavar="FILE", help="gait TOML (or shipped name) for walk scenarios")
    p.add_argument("--json", action="store_true")
    p.add_argument("--report", metavar="FILE", help="also write the report as indented JSON to FILE")
    p.set_defaults(func=cmd_robot)

    p = sub.add_parser("replay", help="run the runtime against a recorded bus log; did it say the same?")
    p.add_argument("log", help="a log written by ers7 run --record (.log, .asc, .blf)")
    p.add_argument("--scenario", help="scenario of the run (default: from LOG.meta.json)")
    p.add_argument("--gait", help="gait of the run (default: from LOG.meta.json)")
    p.add_argument("--json", action="store_true")
    p.add_argument("--report", metavar="FILE", help="also write the report as indented JSON to FILE")
    p.set_defaults(func=cmd_replay)

    p = sub.add_parser("bus", help="the bus contract")
    bsub = p.add_subparsers(dest="bus_command", required=True)
    q = bsub.add_parser("dbc", help="print the path of the DBC file")
    q.set_defaults(func=cmd_bus_dbc)
