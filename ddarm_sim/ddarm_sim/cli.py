"""The ``ddarm`` command line: launch, params, simulate, compare, record, bag, replay,
analyze, animate, reproduce, run-main.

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


def _runs_dir() -> Path:
    """Where runs go by default: runs/ in the current directory."""
    return Path.cwd() / "runs"


def _mark_latest(run_dir: Path) -> None:
    """``runs/latest``: a link to the newest run directory made in runs/ (a run given its
    own --run-dir or --out elsewhere leaves it alone)."""
    run_dir = Path(run_dir)
    if run_dir.parent != _runs_dir():
        return
    run_dir.mkdir(parents=True, exist_ok=True)
    latest = run_dir.parent / "latest"
    if latest.is_symlink() or not latest.exists():
        tmp = run_dir.parent / f".latest-{run_dir.name}"
        tmp.unlink(missing_ok=True)
        tmp.symlink_to(run_dir.name)
        tmp.replace(latest)  # atomic: a reader never finds no link


def _positive(text: str) -> float:
    value = float(text)
    if not value > 0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {text}")
    return value


def _domain_id(text: str) -> int:
    """A ROS_DOMAIN_ID: an integer 0..232 (DDS maps each to UDP ports; above 232 the
    ports of Fast DDS's default mapping leave the 16-bit range)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be an integer 0..{MAX_DOMAIN_ID}, got {text!r}") from None
    if not 0 <= value <= MAX_DOMAIN_ID:
        raise argparse.ArgumentTypeError(f"must be 0..{MAX_DOMAIN_ID}, got {value}")
    return value


#: the largest ROS_DOMAIN_ID (ROS 2's documented range, 0..232)
MAX_DOMAIN_ID = 232


class _Parser(argparse.ArgumentParser):
    """argparse that reports a mistake in one line (exit 2) and points to --help."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def cmd_launch(args) -> int:
    from ddarm_sim.runs.launch import Launcher
    from ddarm_sim.runs.scenario import find_scenario, load_scenario, write_effective_scenario

    path = find_scenario(args.scenario)
    external = _joint_list(getattr(args, "external", None))
    run_dir = Path(args.run_dir) if args.run_dir else _runs_dir() / f"{path.stem}-{time.strftime('%Y%m%d-%H%M%S')}"
    _check_writable(run_dir, "--run-dir")
    if args.no_record and args.analyze:
        raise DDArmError("--analyze reads the run's bag: it cannot go with --no-record")
    if args.set:
        load_scenario(path, overrides=args.set)  # checked before anything is made
    _mark_latest(run_dir)
    if args.set:
        path = write_effective_scenario(path, args.set, run_dir / "scenario.yaml")
    result = Launcher(
        path,
        run_dir,
        layout=args.layout,
        record=not args.no_record,
        domain_id=args.domain_id,
        localhost_only=not args.network,
        quiet=args.quiet,
        external=external,
        startup_timeout_s=getattr(args, "startup_timeout", None),
        realtime=getattr(args, "realtime", False),
        check_progress=None if args.quiet else _check_progress("launch", sys.stdout.isatty()),
    ).run()
    if result.exit_code == 0 and result.bag is not None and args.analyze:
        return _analyze(result.bag, path)
    return result.exit_code


def _joint_list(text: str | None) -> tuple[str, ...]:
    """``joint_4,joint_6`` -> ("joint_4", "joint_6"), each a joint of the arm, once."""
    from ddarm_description.params import load_arm_params

    joints_of_arm = load_arm_params().joint_names
    joints = tuple(j.strip() for j in (text or "").split(",") if j.strip())
    unknown = [j for j in joints if j not in joints_of_arm]
    if unknown:
        raise DDArmError(
            f"--external {text}: {', '.join(unknown)} not a joint of the arm (the joints: {', '.join(joints_of_arm)})"
        )
    if len(set(joints)) != len(joints):
        raise DDArmError(f"--external {text}: a joint named twice")
    return joints


def _check_writable(directory: Path, option: str) -> None:
    """A directory a run can create and write in, checked before anything starts (by
    making and removing a directory in its nearest existing parent)."""
    import shutil
    import tempfile

    parent = Path(directory).resolve()
    while not parent.exists() and parent != parent.parent:
        parent = parent.parent
    try:
        shutil.rmtree(tempfile.mkdtemp(prefix=".ddarm-check-", dir=parent))
    except OSError as exc:
        raise DDArmError(f"{option} {directory}: cannot write there ({exc.strerror or exc})") from None


def cmd_params(args) -> int:
    """The nodes' ROS 2 parameters file for a scenario (to start nodes by hand, or on
    two machines: README, "Two machines")."""
    import yaml

    from ddarm_sim.runs.node_params import node_parameters
    from ddarm_sim.runs.scenario import find_scenario, load_scenario

    path = find_scenario(args.scenario)
    if args.out:
        _check_writable(Path(args.out).parent, "--out")
    params = node_parameters(
        load_scenario(path),
        path,
        Path(args.bag) if args.bag else None,
        layout=args.layout,
        external=_joint_list(args.external),
    )
    text = yaml.safe_dump({n: {"ros__parameters": p} for n, p in params.items()})
    if args.out:
        Path(args.out).write_text(text)
    else:
        print(text, end="")
    return 0


def _analyze(bag: Path, scenario_path: Path | None, start_s: float | None = None, end_s: float | None = None) -> int:
    from ddarm_sim.analysis.report import analyze_bag
    from ddarm_sim.runs.scenario import load_scenario

    report = analyze_bag(
        bag,
        load_scenario(scenario_path) if scenario_path else None,
        start_s,
        end_s,
        progress=_progress("[analyze] reading the bag:", sys.stdout.isatty()),
    )
    print(f"[analyze] report {report}")
    print(f"[analyze] figures {report.parent / 'figures'}")
    return 0


def cmd_analyze(args) -> int:
    from ddarm_sim.runs.scenario import find_scenario

    kept = Path(args.bag).parent / "scenario.yaml"  # the scenario a launched run ran
    scenario = find_scenario(args.scenario) if args.scenario else (kept if kept.is_file() else None)
    return _analyze(Path(args.bag), scenario, args.start, args.end)


def cmd_simulate(args) -> int:
    from ddarm_description.indirect_drive import select_arm
    from ddarm_description.params import load_arm_params
    from ddarm_sim.analysis.report import write_report
    from ddarm_sim.analysis.run_header import header_lines
    from ddarm_sim.analysis.tape import BYTES_PER_ROW, HEAD_ROWS, TapeStream
    from ddarm_sim.runs.scenario import (
        check_room,
        find_scenario,
        free_disk_bytes,
        load_scenario,
        write_effective_scenario,
    )
    from ddarm_sim.runs.simulate import simulate

    def room(s, source: str) -> None:  # a long run's tape goes to disk as it runs
        if s.num_ticks + 1 > HEAD_ROWS:
            where = Path(args.out) if args.out else _runs_dir()
            check_room(
                s,
                source,
                BYTES_PER_ROW,
                f"its tape, written to {where} as it runs,",
                available=free_disk_bytes(where),
                resource="disk",
            )

    tty = sys.stdout.isatty()
    if args.out:
        _check_writable(Path(args.out), "--out")
    params = load_arm_params()  # the arm's data, read once
    source = find_scenario(args.scenario)
    scenario = load_scenario(source, params, room=room, progress=_check_progress("simulate", tty), overrides=args.set)
    t0 = time.monotonic()
    progress = _progress("[simulate]", tty)

    out = Path(args.out) if args.out else _runs_dir() / f"{scenario.name}-simulate"
    _mark_latest(out)
    if args.set:
        write_effective_scenario(source, args.set, out / "scenario.yaml")
    title = f"DDArm simulate: {scenario.name}"
    header = header_lines(scenario, None, [], "ddarm simulate (in-process)")
    rows = scenario.num_ticks + 1
    if rows <= HEAD_ROWS:  # the whole tape in memory: tape.npz
        tape = simulate(scenario, params, progress=progress)
        _done(scenario, t0, tty)
        out.mkdir(parents=True, exist_ok=True)
        _remove_streamed(out / "tape")
        tape.save(out / "tape.npz")
        report = write_report(tape, out, title, scenario, header=header)
        print(f"[simulate] tape {out / 'tape.npz'}; report {report}")
        return 0
    _remove_streamed(out / "tape")
    (out / "tape.npz").unlink(missing_ok=True)
    stream = TapeStream(out / "tape", rows, select_arm(scenario.arm, params).joint_names)
    try:
        result = simulate(scenario, params, progress=progress, tape=stream)
    except KeyboardInterrupt:
        stream.close()
        print(f"\n[simulate] interrupted: {stream.written} of {rows} rows in {out / 'tape'}", file=sys.stderr)
        return 130
    _done(scenario, t0, tty)
    head_s = float(result.head.time_s[-1])
    report = write_report(
        result.head,
        out,
        title,
        scenario,
        figures_tape=result.decimated,
        note=f"{result.num_rows} ticks, {scenario.duration_s:g} s simulated. "
        f"Metrics over the first {head_s:g} s ({result.head.num_rows} ticks); figures of "
        f"the whole run, every {result.stride}th tick; the whole tape: `Tape.open('tape')` "
        f"(one .npy per field, memory-mapped).",
        header=header,
    )
    print(f"[simulate] tape {out / 'tape'} ({result.num_rows} rows, one .npy per field); report {report}")
    return 0


def _progress(label: str, tty: bool):
    """``progress(k, n)``: k of n done, shown in place on a terminal, a line each tenth
    when piped."""
    shown = [-1]

    def show(k: int, n: int) -> None:
        if tty:
            if k == n or k % 1000 == 0:
                print(f"\r{label} {k / max(n, 1):5.1%}", end="\n" if k == n else "", flush=True)
        elif (tenth := 10 * k // max(n, 1)) > shown[0]:
            shown[0] = tenth
            print(f"{label} {k / max(n, 1):5.1%}", flush=True)

    return show


#: a run with more ticks than this shows the progress of its reference's check (about 5 s
#: of it at 5 us a tick: check_reference_limits)
CHECK_PROGRESS_TICKS = 1_000_000


def _check_progress(command: str, tty: bool):
    """The progress of the reference's check, for a run long enough to make it felt."""
    show = _progress(f"[{command}] checking the reference's limits:", tty)
    return lambda k, n: show(k, n) if n > CHECK_PROGRESS_TICKS else None


def _done(scenario, t0: float, tty: bool) -> None:
    print(
        f"{chr(13) if tty else ''}[simulate] {scenario.name}: {scenario.duration_s:g} s simulated in "
        f"{time.monotonic() - t0:.1f} s wall"
    )


def _remove_streamed(directory: Path) -> None:
    """An earlier run's streamed tape in the output directory (only a tape: it has
    joint_names.txt and .npy files alone)."""
    import shutil

    if directory.is_dir():
        files = list(directory.iterdir())
        if not all(f.name == "joint_names.txt" or f.suffix == ".npy" for f in files):
            raise DDArmError(
                f"{directory}: exists and is not a tape written by `ddarm simulate`; remove it or choose another --out"
            )
        shutil.rmtree(directory)


def cmd_animate(args) -> int:
    from ddarm_sim.analysis.animation import animate, frames_from_bag, progress_bar

    try:
        azim, elev = (float(x) for x in args.view.split(","))
    except ValueError:
        raise DDArmError(f"--view needs AZIMUTH,ELEVATION in degrees, got {args.view!r}") from None
    if not args.fps > 0:
        raise DDArmError("--fps must be > 0")
    _check_writable(Path(args.out).parent, "--out")
    frames = frames_from_bag(Path(args.bag), fps=args.fps, start_s=args.start, end_s=args.end)
    out = animate(
        frames,
        Path(args.out),
        fps=args.fps,
        view=(azim, elev),
        title=Path(args.bag).resolve().parent.name,
        progress=progress_bar,
    )
    print(
        f"[animate] {len(frames.arm)} frames, {frames.time_s[0]:.3f}-{frames.time_s[-1]:.3f} s simulated"
        f"{', reference as a ghost' if frames.ghost is not None else ''}: {out}"
    )
    return 0


def cmd_compare(args) -> int:
    from ddarm_sim.experiments.compare import compare
    from ddarm_sim.runs.scenario import find_scenario, load_scenario

    scenario = load_scenario(find_scenario(args.scenario))
    names = [c.strip() for c in args.controllers.split(",") if c.strip()]
    if len(names) < 1:
        raise DDArmError("--controllers needs at least one name")
    out = Path(args.out) if args.out else _runs_dir() / f"{scenario.name}-compare"
    _check_writable(out, "--out")
    print(f"[compare] report {compare(scenario, names, out)}")
    return 0


def cmd_record(args) -> int:
    """The recorder node, stopped cleanly (its bag closed) on SIGINT, SIGTERM or SIGHUP;
    it also ends by itself if this command is killed."""
    import os
    import signal

    from ddarm_sim.runs.processes import GraphProcess, executable_path, stop_all

    _check_writable(Path(args.output).parent, "--output")
    argv = [str(executable_path("ddarm_sim", "recorder")), "--ros-args", "-p", f"output:={args.output}"]
    if args.topics:
        argv += ["-p", "topics:=[" + ",".join(f"'{t}'" for t in args.topics) + "]", "-p", "all_topics:=false"]
    stop: list[int] = []
    previous = {
        s: signal.signal(s, lambda n, f: stop.append(n)) for s in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)
    }
    proc = GraphProcess(argv, dict(os.environ), None, "recorder")
    try:
        while proc.alive() and not stop:
            time.sleep(0.05)
    finally:
        stop_all([proc], timeout=10.0)
        for s, handler in previous.items():
            signal.signal(s, handler)
    if stop:
        print(f"[record] stopped by {signal.Signals(stop[0]).name}; bag {args.output}")
    return proc.returncode if proc.returncode not in (None, -signal.SIGINT, -signal.SIGTERM) else 0


def cmd_bag(args) -> int:
    from ddarm_sim.recording.bag import info
    from ddarm_sim.recording.recover import recover

    summary = recover(Path(args.bag)) if args.action == "recover" else info(Path(args.bag))
    print(summary.text())
    return 0


def cmd_replay(args) -> int:
    import os

    from ddarm_sim.runs.replay import replay

    domain = os.environ.get("ROS_DOMAIN_ID", "0")
    scope = os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE", "SUBNET").lower().replace("localhost", "localhost only")
    print(f"[replay] publishing on ROS_DOMAIN_ID={domain} (discovery: {scope})", flush=True)
    n = replay(
        Path(args.bag),
        rate=args.rate,
        start_offset_s=args.start_offset,
        topics=args.topics or None,
        loop=args.loop,
        say=lambda line: print(line, flush=True),
    )
    print(f"[replay] {n} messages published")
    if n == 0:
        print("ddarm: warning: nothing was published", file=sys.stderr)
        return 1
    return 0


def cmd_reproduce(args) -> int:
    from ddarm_sim.experiments.reproduce import reproduce

    report = reproduce(Path(args.out) if args.out else Path.cwd() / "report", everything=args.all)
    print(f"[reproduce] report {report}")
    print(f"[reproduce] figures {report.parent}/*.png; runs (bags, per-run reports) {report.parent / 'runs'}")
    return 0


RUN_MAIN = ["launch", "default", "--quiet", "--analyze"]


def cmd_run_main(args) -> int:
    """One default run: ``ddarm launch default --quiet --analyze`` (RUN_MAIN)."""
    return cmd_launch(parser().parse_args(RUN_MAIN))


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


def parser() -> argparse.ArgumentParser:
    p = _Parser(prog="ddarm", description=__doc__)
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)
    s = sub.add_parser("launch", help="run a scenario's node graph (recorded)")
    s.add_argument("scenario", help="scenario file or shipped scenario name")
    s.add_argument("--run-dir", help="output directory (default: runs/<scenario>-<time> in the current directory)")
    s.add_argument(
        "--layout",
        choices=("container", "composed", "separate"),
        default="composed",
        help="processes: every node in one process (container, the fastest), the servos in one "
        "process (composed, the default), or one process per node (separate); "
        "ddarm_sim/README.md, Layouts",
    )
    s.add_argument("--no-record", action="store_true", help="do not record a bag")
    s.add_argument(
        "--domain-id",
        type=_domain_id,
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
    s.add_argument("--rate", type=_positive, default=1.0, help="playback speed (> 0; 2: twice as fast)")
    s.add_argument("--start-offset", type=float, default=0.0, help="seconds into the bag")
    s.add_argument("--topics", nargs="*", help="only these topics (default: all)")
    s.add_argument("--loop", action="store_true", help="start again from the beginning at the end, until Ctrl-C")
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
        page.description = page.description or f"{choice.help[0].upper()}{choice.help[1:]}."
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


if __name__ == "__main__":
    sys.exit(main())
