"""The ``ddarm`` subcommands that make runs: launch, params, simulate, compare,
reproduce, run-main (the parser is in __init__.py)."""

from __future__ import annotations

import sys
import time
from pathlib import Path

from ddarm_description.errors import DDArmError
from ddarm_sim.cli.arguments import check_writable, joint_list, mark_latest, runs_dir
from ddarm_sim.cli.bag_commands import analyze
from ddarm_sim.cli.progress import check_progress, done_line, progress_bar


def cmd_launch(args) -> int:
    from ddarm_sim.runs.launch import Launcher
    from ddarm_sim.runs.overrides import write_effective_scenario
    from ddarm_sim.runs.scenario import find_scenario, load_scenario

    path = find_scenario(args.scenario)
    external = joint_list(getattr(args, "external", None))
    run_dir = Path(args.run_dir) if args.run_dir else runs_dir() / f"{path.stem}-{time.strftime('%Y%m%d-%H%M%S')}"
    check_writable(run_dir, "--run-dir")
    if args.no_record and args.analyze:
        raise DDArmError("--analyze reads the run's bag: it cannot go with --no-record")
    if args.set:
        load_scenario(path, overrides=args.set)  # checked before anything is made
    mark_latest(run_dir)
    if args.set:
        path = write_effective_scenario(path, args.set, run_dir / "scenario.yaml")
    result = Launcher(
        path,
        run_dir,
        layout=args.layout,  # None: composed, or the container with --realtime
        record=not args.no_record,
        domain_id=args.domain_id,
        localhost_only=not args.network,
        quiet=args.quiet,
        external=external,
        startup_timeout_s=getattr(args, "startup_timeout", None),
        realtime=getattr(args, "realtime", False),
        view_port=getattr(args, "view", None),
        check_progress=None if args.quiet else check_progress("launch", sys.stdout.isatty()),
    ).run()
    if result.exit_code == 0 and result.bag is not None and args.analyze:
        return analyze(result.bag, path)
    return result.exit_code


def cmd_params(args) -> int:
    """The nodes' ROS 2 parameters file for a scenario (to start nodes by hand, or on
    two machines: ddarm_sim/runs/README.md)."""
    import yaml

    from ddarm_sim.runs.node_params import node_parameters
    from ddarm_sim.runs.scenario import find_scenario, load_scenario

    path = find_scenario(args.scenario)
    if args.out:
        check_writable(Path(args.out).parent, "--out")
    params = node_parameters(
        load_scenario(path),
        path,
        Path(args.bag) if args.bag else None,
        layout=args.layout,
        external=joint_list(args.external),
    )
    text = yaml.safe_dump({n: {"ros__parameters": p} for n, p in params.items()})
    if args.out:
        Path(args.out).write_text(text)
    else:
        print(text, end="")
    return 0


def cmd_simulate(args) -> int:
    from ddarm_description.indirect_drive import select_arm
    from ddarm_description.params import load_arm_params
    from ddarm_sim.analysis.report import write_report
    from ddarm_sim.analysis.run_header import header_lines
    from ddarm_sim.analysis.tape import BYTES_PER_ROW, HEAD_ROWS, StreamedTape, Tape, TapeStream
    from ddarm_sim.runs.overrides import write_effective_scenario
    from ddarm_sim.runs.scenario import check_room, find_scenario, free_disk_bytes, load_scenario
    from ddarm_sim.runs.simulate import simulate

    def room(s, source: str) -> None:  # a long run's tape goes to disk as it runs
        if s.num_ticks + 1 > HEAD_ROWS:
            where = Path(args.out) if args.out else runs_dir()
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
        check_writable(Path(args.out), "--out")
    params = load_arm_params()  # the arm's data, read once
    source = find_scenario(args.scenario)
    scenario = load_scenario(source, params, room=room, progress=check_progress("simulate", tty), overrides=args.set)
    t0 = time.monotonic()
    progress = progress_bar("[simulate]", tty)

    out = Path(args.out) if args.out else runs_dir() / f"{scenario.name}-simulate"
    mark_latest(out)
    if args.set:
        write_effective_scenario(source, args.set, out / "scenario.yaml")
    title = f"DDArm simulate: {scenario.name}"
    header = header_lines(scenario, None, [], "ddarm simulate (in-process)")
    rows = scenario.num_ticks + 1
    if rows <= HEAD_ROWS:  # the whole tape in memory: tape.npz
        tape = simulate(scenario, params, progress=progress)
        assert isinstance(tape, Tape)  # simulate's own TapeBuilder builds a Tape
        done_line(scenario, t0, tty)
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
    assert isinstance(result, StreamedTape)  # a TapeStream builds a StreamedTape
    done_line(scenario, t0, tty)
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


def cmd_compare(args) -> int:
    from ddarm_sim.experiments.compare import compare
    from ddarm_sim.runs.scenario import find_scenario, load_scenario

    scenario = load_scenario(find_scenario(args.scenario))
    names = [c.strip() for c in args.controllers.split(",") if c.strip()]
    if len(names) < 1:
        raise DDArmError("--controllers needs at least one name")
    out = Path(args.out) if args.out else runs_dir() / f"{scenario.name}-compare"
    check_writable(out, "--out")
    print(f"[compare] report {compare(scenario, names, out)}")
    return 0


def cmd_reproduce(args) -> int:
    from ddarm_sim.experiments.reproduce import reproduce

    report = reproduce(Path(args.out) if args.out else Path.cwd() / "report", everything=args.all)
    print(f"[reproduce] report {report}")
    print(f"[reproduce] figures {report.parent}/*.png; runs (bags, per-run reports) {report.parent / 'runs'}")
    return 0


def cmd_sweep(args) -> int:
    """A sweep on Dask: its table, plots and report in --out."""
    from ddarm_sim.sweeps.sweep import sweep

    out = Path(args.out) if args.out else runs_dir() / f"sweep-{Path(args.spec).stem}"
    check_writable(out, "--out")
    t0 = time.monotonic()
    r = sweep(Path(args.spec), out, scheduler=args.scheduler, workers=args.workers)
    print(
        f"[sweep] {r.trials} trials ({r.ran} run now, {r.trials - r.ran} done before), {r.failed} failed, "
        f"in {time.monotonic() - t0:.1f} s; table {r.table}; report {r.report}"
    )
    return 1 if r.failed else 0
