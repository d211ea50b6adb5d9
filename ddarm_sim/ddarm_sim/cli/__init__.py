"""The ``ddarm`` command line: launch, params, simulate, compare, record, bag, replay,
analyze, animate, sweep, reproduce, run-main.

Every subcommand has --help. Localhost-only discovery and a fresh ROS domain are the
defaults; --network opens discovery to the network (risk: anyone on the subnet with
the same domain ID can read and command the simulated arm).
"""

from __future__ import annotations

import argparse
import sys
import time
import warnings
from pathlib import Path

from ddarm_description.errors import DDArmError, DDArmWarning
from ddarm_sim.cli.arguments import MAX_DOMAIN_ID, domain_id, port_number, positive, positive_int
from ddarm_sim.cli.bag_commands import cmd_analyze, cmd_animate, cmd_bag, cmd_record, cmd_replay
from ddarm_sim.cli.run_commands import cmd_compare, cmd_launch, cmd_params, cmd_reproduce, cmd_simulate, cmd_sweep


class _Parser(argparse.ArgumentParser):
    """argparse that reports a mistake in one line (exit 2) and points to --help."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def _add_view(s: argparse.ArgumentParser, what: str) -> None:
    """A runner's --view [PORT] (launch, replay): the live view (nodes/view_node.py)."""
    s.add_argument(
        "--view",
        nargs="?",
        const=8765,
        type=port_number,
        metavar="PORT",
        help=f"serve {what} to Foxglove on ws://127.0.0.1:PORT (default 8765); ddarm_sim/graph/README.md",
    )


def _add_set(s: argparse.ArgumentParser) -> None:
    """A runner's --set KEY=VALUE (launch, simulate)."""
    s.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="change a scenario key for this run (repeatable), checked as the file is: e.g. "
        "--set duration_s=2.0 --set plant.seed=7 --set reference[0].amplitude_deg=20; the run "
        "directory keeps the scenario as run (scenario.yaml)",
    )


RUN_MAIN = ["launch", "default", "--quiet", "--analyze"]


def cmd_run_main(args) -> int:
    """One default run: ``ddarm launch default --quiet --analyze`` (RUN_MAIN)."""
    return cmd_launch(parser().parse_args(RUN_MAIN))


def parser() -> argparse.ArgumentParser:
    p = _Parser(prog="ddarm", description=__doc__)
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)
    s = sub.add_parser("launch", help="run a scenario's node graph (recorded)")
    s.add_argument("scenario", help="scenario file or shipped scenario name")
    s.add_argument("--run-dir", help="output directory (default: runs/<scenario>-<time> in the current directory)")
    s.add_argument(
        "--layout",
        choices=("container", "composed", "separate"),
        help="processes: every node in one process (container, the fastest; the default with "
        "--realtime), the servos in one process (composed, the default), or one process per "
        "node (separate); ddarm_sim/README.md, Layouts",
    )
    s.add_argument("--no-record", action="store_true", help="do not record a bag")
    s.add_argument(
        "--domain-id",
        type=domain_id,
        help=f"ROS_DOMAIN_ID, 0..{MAX_DOMAIN_ID} (default: a free one, picked per run and printed)",
    )
    s.add_argument(
        "--network",
        action="store_true",
        help="open discovery to the network (default: localhost only); anyone on the subnet "
        "with the domain ID can then read and command the arm",
    )
    s.add_argument("--quiet", action="store_true", help="show progress only, not node logs")
    s.add_argument("--analyze", action="store_true", help="analyse the bag afterwards")
    s.add_argument(
        "--external",
        metavar="JOINTS",
        help="joints your own controller commands, e.g. joint_4 or joint_4,joint_6: no DDArm "
        "servo for them; start your node before or after (ddarm_control/OWN_CONTROLLER.md)",
    )
    s.add_argument(
        "--realtime",
        action="store_true",
        help="the plant steps on the wall clock with each joint's latest command (not lockstep: "
        "for controllers that are not lockstep-aware; not bit-identical); the run ends "
        "with how fresh the commands were",
    )
    _add_view(s, "the run live (not in the lockstep: the run's bits do not change)")
    s.add_argument(
        "--startup-timeout",
        type=float,
        metavar="S",
        help="how long the plant holds tick 0 for every joint's first command (default 60 s)",
    )
    _add_set(s)
    s.set_defaults(func=cmd_launch)
    s = sub.add_parser("params", help="the nodes' parameters file for a scenario (start nodes by hand)")
    s.add_argument("scenario", help="scenario file or shipped scenario name (ddarm_sim/scenarios/)")
    s.add_argument("--bag", help="the recorder's output bag (default: no recorder)")
    s.add_argument("--out", help="file to write (default: stdout)")
    s.add_argument(
        "--layout",
        choices=("container", "composed", "separate"),
        default="composed",
        help="as for launch: the file then has a `container` entry (container), or the "
        "servos as six `servo` processes (separate); default composed",
    )
    s.add_argument("--external", metavar="JOINTS", help="no servo for these joints (as for launch)")
    s.set_defaults(func=cmd_params)
    s = sub.add_parser("simulate", help="run a scenario in-process (no ROS), bit-identical to the graph")
    s.add_argument("scenario", help="scenario file or shipped scenario name (ddarm_sim/scenarios/)")
    s.add_argument(
        "--out",
        help="output directory: tape.npz (or, for a run longer than 65 536 ticks, "
        "tape/, one .npy per field, written as it runs) and the report",
    )
    _add_set(s)
    s.set_defaults(func=cmd_simulate)
    s = sub.add_parser("animate", help="a 3-D animation of the arm from a bag (GIF; MP4 with ffmpeg)")
    s.add_argument("bag", help="bag directory (or one of its .mcap files)")
    s.add_argument("--out", required=True, help="file to write: .gif, or .mp4 where ffmpeg is installed")
    s.add_argument("--start", type=float, default=0.0, help="from this simulated time (s)")
    s.add_argument("--end", type=float, help="to this simulated time (s; default: the end)")
    s.add_argument("--fps", type=float, default=25.0, help="frames per second of simulated time (default 25)")
    s.add_argument("--view", default="45,25", help="AZIMUTH,ELEVATION of the camera in degrees (default 45,25)")
    s.set_defaults(func=cmd_animate)
    s = sub.add_parser("compare", help="one scenario under several controllers: one report, overlaid figures")
    s.add_argument("scenario", help="scenario file or shipped scenario name (ddarm_sim/scenarios/)")
    s.add_argument(
        "--controllers",
        default="paper,computed_torque",
        help="comma-separated: paper (the scenario as written), computed_torque, or "
        "package.module:Class (default: paper,computed_torque)",
    )
    s.add_argument("--out", help="output directory (default: runs/<scenario>-compare)")
    s.set_defaults(func=cmd_compare)
    s = sub.add_parser("record", help="record topics into a rosbag2-compatible MCAP bag")
    s.add_argument("--output", "-o", required=True, help="bag directory to create")
    s.add_argument("topics", nargs="*", help="name:pkg/msg/Type (default: all topics)")
    s.set_defaults(func=cmd_record)
    s = sub.add_parser("bag", help="bag info | bag recover")
    s.add_argument(
        "action",
        choices=("info", "recover"),
        help="info: the bag's topics, counts and time span; recover: rewrite a bag a killed "
        "recorder left without its summary from its readable records",
    )
    s.add_argument("bag", help="bag directory (or one of its .mcap files)")
    s.set_defaults(func=cmd_bag)
    s = sub.add_parser("replay", help="re-publish a bag with its timing and /clock")
    s.add_argument("bag", help="bag directory (or one of its .mcap files)")
    s.add_argument("--rate", type=positive, default=1.0, help="playback speed (> 0; 2: twice as fast)")
    s.add_argument("--start-offset", type=float, default=0.0, help="seconds into the bag")
    s.add_argument("--topics", nargs="*", help="only these topics (default: all)")
    s.add_argument("--loop", action="store_true", help="start again from the beginning at the end, until Ctrl-C")
    _add_view(s, "the replay while it plays")
    s.set_defaults(func=cmd_replay)
    s = sub.add_parser("analyze", help="metrics, figures and a report from a bag")
    s.add_argument("bag", help="bag directory (or one of its .mcap files)")
    s.add_argument(
        "--scenario",
        help="scenario of the run (for sinusoid metrics; default: the run directory's scenario.yaml, which ddarm launch keeps)",
    )
    s.add_argument("--start", type=float, help="analyse from this simulated time (s; default: the start)")
    s.add_argument(
        "--end",
        type=float,
        help="analyse up to this simulated time (s; default: the end, or HEAD_ROWS "
        "ticks after the start, whichever is first)",
    )
    s.set_defaults(func=cmd_analyze)
    s = sub.add_parser("sweep", help="a scenario over axes of its keys, with trials, on Dask: table and plots")
    s.add_argument("spec", help="the sweep's YAML file (ddarm_sim/sweeps/README.md)")
    s.add_argument("--out", help="results directory (default runs/sweep-<spec>); a rerun skips finished trials")
    s.add_argument("--workers", type=positive_int, default=2, help="local worker processes (default 2)")
    s.add_argument(
        "--scheduler", help="an existing Dask cluster's scheduler, e.g. tcp://HOST:8786 (its workers run DDArm)"
    )
    s.set_defaults(func=cmd_sweep)
    s = sub.add_parser("reproduce", help="the paper's experiments and report/README.md")
    s.add_argument("--all", action="store_true", help="every experiment (default: steps and feedforward)")
    s.add_argument("--out", help="report directory (default report/)")
    s.set_defaults(func=cmd_reproduce)
    s = sub.add_parser(
        "run-main",
        help="the main job: default scenario launched, recorded, analysed",
        description=f"The default scenario through the graph, recorded and analysed: `ddarm {' '.join(RUN_MAIN)}`.",
    )
    s.set_defaults(func=cmd_run_main)
    for choice in sub._choices_actions:  # `ddarm X --help` opens with what the list says of X
        page = sub.choices[choice.dest]
        what = choice.help or ""
        page.description = page.description or f"{what[:1].upper()}{what[1:]}."
    return p


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    """DDArm's own warnings as one line each; any other as Python shows it."""
    if issubclass(category, DDArmWarning):
        print(f"ddarm: warning: {message}", file=sys.stderr)
    else:
        _python_show_warning(message, category, filename, lineno, file, line)


_python_show_warning = warnings.showwarning


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    with warnings.catch_warnings():
        warnings.showwarning = _show_warning
        warnings.simplefilter("always", DDArmWarning)
        try:
            return args.func(args)
        except DDArmError as exc:
            print(f"ddarm: error: {exc}", file=sys.stderr)
            return 2
