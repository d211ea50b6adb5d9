"""The docs' examples run as written: every ```python block of README.md,
ddarm_sim/README.md, the trajectories README and OWN_CONTROLLER.md is taken verbatim from
the file and run (a test module among them runs under pytest in a directory of its own,
as a user's would); README.md's First run commands one after the other in a directory of
a user's; the bash blocks of README.md's "Your own controller", the runs README's "Two machines",
OWN_CONTROLLER.md and the sweeps README (its spec, locally and on a scheduler); the yaml
blocks (OWN_CONTROLLER.md's controller entries in a scenario, MoveIt's controller
configuration against the action server); ros2_ws/README.md's `ros2 run` lines (README.md
shows the same block); the experiments README's `ddarm reproduce --all` against its table;
every `ddarm ...` the docs show names a real subcommand and real options, and every
link between the docs reaches its file and heading. Not run: the runs README's Security
block (`ros2 security` is ros2cli's, not on PyPI)."""

from __future__ import annotations

import os
import re
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
TRAJECTORIES = "ddarm_control/ddarm_control/trajectories/README.md"
RUNS = "ddarm_sim/ddarm_sim/runs/README.md"
DOCS = [ROOT / p for p in ("README.md", "ddarm_sim/README.md", TRAJECTORIES, "ddarm_control/OWN_CONTROLLER.md")]


def blocks() -> list[tuple[str, int, str]]:
    out = []
    for doc in DOCS:
        for k, code in enumerate(re.findall(r"```python\n(.*?)```", doc.read_text(), re.S)):
            out.append((doc.relative_to(ROOT).as_posix(), k, code))
    return out


BLOCKS = blocks()


def test_the_docs_have_examples():
    assert len(BLOCKS) >= 3


@pytest.mark.ros
@pytest.mark.parametrize("doc,k,code", BLOCKS, ids=[f"{d}#{k}" for d, k, _ in BLOCKS])
def test_example_runs_as_written(doc, k, code, tmp_path):
    env = dict(os.environ)
    graph = None
    if "needs a running graph" in code:  # e.g. the trajectory sender: beside `ddarm launch hold`
        from ddarm_sim.runs.processes import GraphProcess, graph_env, pick_domain_id

        env = graph_env(pick_domain_id())
        graph = GraphProcess(
            [
                sys.executable,
                "-m",
                "ddarm_sim.cli",
                "launch",
                "hold",
                "--run-dir",
                str(tmp_path / "run"),
                "--domain-id",
                env["ROS_DOMAIN_ID"],
            ],
            env,
            tmp_path / "launch.log",
            "launch",
        )
        assert graph.wait_for_output("[launch] simulated", timeout=180), graph.log()[-3000:]
    if "def test_" in code:  # a user's test module: run it with pytest, from its own directory
        (tmp_path / "test_example.py").write_text(code)
        argv = [
            sys.executable,
            "-m",
            "pytest",
            "-q",
            "-p",
            "no:cacheprovider",
            "--rootdir",
            str(tmp_path),
            "-c",
            os.devnull,
            str(tmp_path / "test_example.py"),
        ]
    else:
        (tmp_path / "example.py").write_text(code)
        argv = [sys.executable, str(tmp_path / "example.py")]
    try:
        out = subprocess.run(argv, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
    finally:
        if graph is not None:
            graph.stop()
    assert out.returncode == 0, f"{doc} example {k}:\n{out.stdout[-3000:]}\n{out.stderr[-3000:]}"


def test_own_controller_s_options_argument_reaches_the_node_as_written(tmp_path):
    """ddarm_control/OWN_CONTROLLER.md's `-p options:=...` for the controller node, as
    written there: rcl parses it into the JSON string the node reads (a bare JSON object
    is a YAML map to rcl, which it refuses before the node exists). The options are then
    the class's: computed_torque takes damping_factor, so the node starts; an option the
    class lacks would be named."""
    import shlex

    from ddarm_sim.runs.processes import GraphProcess, executable_path, graph_env, pick_domain_id

    text = (ROOT / "ddarm_control" / "OWN_CONTROLLER.md").read_text()
    command = re.search(r"`(ros2 run ddarm_control controller --ros-args .*?)`", text.replace("\n", " "), re.S).group(1)
    documented = next(a for a in shlex.split(command) if a.startswith("options:="))
    argv = [
        str(executable_path("ddarm_control", "controller")),
        "--ros-args",
        "-p",
        "class_path:=computed_torque",
        "-p",
        "joints:=[joint_4]",
        "-p",
        documented.replace('"kp": 50.0', '"damping_factor": 0.9'),
    ]
    proc = GraphProcess(argv, graph_env(pick_domain_id()), tmp_path / "controller.log", "controller")
    try:
        assert proc.wait_for_output("ready for joint_4", timeout=60), proc.log()
    finally:
        proc.stop()


def first_run_commands() -> list[str]:
    """The `ddarm` lines of README.md's "First run" block, comments cut."""
    text = (ROOT / "README.md").read_text()
    block = re.search(r"## First run\n+```bash\n(.*?)```", text, re.S)
    assert block, "README.md has no First run block"
    lines = [line.split("#")[0].strip() for line in block.group(1).splitlines()]
    return [line for line in lines if line.startswith("ddarm ")]


@pytest.mark.ros
def test_the_first_run_commands_run_as_written(tmp_path):
    """README.md's First run, each `ddarm` line as written, in a directory of a user's."""
    import shlex

    from ddarm_sim.runs.processes import graph_env, pick_domain_id

    commands = first_run_commands()
    assert len(commands) >= 5 and commands[0].startswith("ddarm launch")
    env = graph_env(pick_domain_id())
    for line in commands:
        argv = [sys.executable, "-m", "ddarm_sim.cli", *shlex.split(line)[1:]]
        out = subprocess.run(argv, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600)
        assert out.returncode == 0, f"`{line}`:\n{out.stdout[-3000:]}\n{out.stderr[-3000:]}"
    # the animation is in the launched run's directory (the later `ddarm simulate` made a newer one)
    gifs = list((tmp_path / "runs").glob("*/arm.gif"))
    assert len(gifs) == 1 and gifs[0].stat().st_size > 0 and (gifs[0].parent / "bag").is_dir()


def documented_commands() -> list[tuple[str, str]]:
    """Every `ddarm ...` the docs show: each line of a bash block that starts with it, and
    each inline code span that does (``ddarm launch/record/replay/bag`` names several)."""
    import subprocess as sp

    docs = sp.run(["git", "ls-files", "*.md"], cwd=ROOT, capture_output=True, text=True, check=True).stdout.split()
    found = []
    for name in docs:
        text = (ROOT / name).read_text()
        for block in re.findall(r"```(?:bash|sh|console)\n(.*?)```", text, re.S):
            for line in block.splitlines():
                line = line.split("#")[0].strip()
                if line.startswith("ddarm "):
                    found.append((name, line))
        prose = re.sub(r"```.*?```", "", text, flags=re.S)
        found += [(name, span) for span in re.findall(r"`(ddarm [^`]+)`", prose)]
    return found


def _slug(heading: str) -> str:
    """A heading's anchor as GitHub makes it: lower case, punctuation dropped, spaces to -."""
    return re.sub(r"[^\w\- ]", "", heading.strip().lower()).replace(" ", "-")


def test_every_link_between_the_docs_reaches_its_file_and_heading():
    """A relative link in a tracked .md file names a file that exists and, with an anchor,
    a heading of that file (a page moved or a heading renamed breaks none silently)."""
    import subprocess as sp

    docs = sp.run(["git", "ls-files", "*.md"], cwd=ROOT, capture_output=True, text=True, check=True).stdout.split()
    assert len(docs) > 10
    broken = []
    for name in docs:
        doc = ROOT / name
        prose = re.sub(r"```.*?```", "", doc.read_text(), flags=re.S)
        for target in re.findall(r"\]\(([^)\s]+)\)", prose):
            if re.match(r"[a-z]+:", target):  # https:, mailto:
                continue
            path, _, anchor = target.partition("#")
            linked = (doc.parent / path).resolve() if path else doc
            if not linked.exists():
                broken.append(f"{name}: {target}: no file {path}")
            elif anchor and linked.suffix == ".md":
                headings = {_slug(h) for h in re.findall(r"^#+ (.*)$", linked.read_text(), re.M)}
                if anchor not in headings:
                    broken.append(f"{name}: {target}: no heading #{anchor} in {path or name}")
    assert not broken, "\n".join(broken)


def test_every_documented_ddarm_command_names_a_real_subcommand_and_options():
    """A doc that names a subcommand or an option the CLI does not have (renamed, removed)
    fails here: each command's subcommand (``bag info``: both words) and each ``--option``
    must be the parser's; placeholders (SCENARIO, <run>, ...) are not checked."""
    import argparse

    from ddarm_sim.cli import parser

    top = next(a for a in parser()._actions if isinstance(a, argparse._SubParsersAction)).choices
    commands = documented_commands()
    assert len(commands) > 50
    wrong = []
    for doc, command in commands:
        words = command.split()[1:]
        names = re.split(r"[/|]", words[0])
        for name in names:
            p = top.get(name)
            if p is None:
                wrong.append(f"{doc}: `{command}`: no subcommand {name!r}")
                continue
            rest = words[1:] if len(names) == 1 else []
            first = next((a for a in p._actions if not a.option_strings and a.dest != "help"), None)
            words_of_first = getattr(first, "choices", None)  # `bag info`: an action word
            if words_of_first and rest and rest[0] not in words_of_first and rest[0].islower():
                wrong.append(f"{doc}: `{command}`: {name} has no {rest[0]!r}")
            options = {o for action in p._actions for o in action.option_strings}
            for word in rest:
                option = word.split("=")[0]
                if option.startswith("--") and option not in options:
                    wrong.append(f"{doc}: `{command}`: {name} has no option {option}")
    assert not wrong, "\n".join(wrong)


@pytest.mark.ros
def test_the_two_machines_commands_run_as_written_on_one_machine(tmp_path):
    """The runs README's "Two machines" block, as written, both machines' parts on
    this one: the domain is the test's own and discovery stays on localhost (the only
    two substitutions, named here), machine B's servos start first in the background (on
    one machine the plant's line would otherwise hold the shell), and the recorder is
    stopped with a Ctrl-C once the plant has ended, as a user stops it. The bag is then
    the run of `ddarm simulate`, bit for bit."""
    import signal

    from ddarm_sim.runs.processes import claim_domain
    from ddarm_sim.testing import assert_same_bits

    text = (ROOT / RUNS).read_text()
    block = re.search(r"## Two machines\n.*?```bash\n(.*?)```", text, re.S).group(1)
    both, rest = block.split("# machine A:")
    machine_a, machine_b = rest.split("# machine B:")
    lease = claim_domain()
    both = both.replace("ROS_DOMAIN_ID=42", f"ROS_DOMAIN_ID={lease.id}").replace("=SUBNET", "=LOCALHOST")
    assert f"ROS_DOMAIN_ID={lease.id}" in both and "=LOCALHOST" in both
    servos = [line for line in machine_b.splitlines() if line.startswith("ros2_ws/")]
    assert len(servos) == 1
    script = f"{both}\n{servos[0]} &\n# machine A:{machine_a}\n"
    for name in ("ros2_ws", ".venv"):  # a user's checkout: this one's, in a directory of the test's
        (tmp_path / name).symlink_to(ROOT / name)
    env = {k: v for k, v in os.environ.items() if not k.startswith(("ROS_", "FASTRTPS_", "FASTDDS_"))}
    proc = subprocess.Popen(
        ["bash", "-c", script],
        cwd=tmp_path,
        env=env,
        start_new_session=True,
        stdout=open(tmp_path / "log", "wb"),
        stderr=subprocess.STDOUT,
    )
    try:
        code = proc.wait(timeout=300)  # the plant's line ends with its run (duration_s)
        log = (tmp_path / "log").read_text(errors="replace")
        assert code == 0, log[-3000:]
    finally:
        try:
            os.killpg(proc.pid, signal.SIGINT)  # the recorder and the rest, as a Ctrl-C
        except ProcessLookupError:
            pass
        time.sleep(0.5)
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline and _group_alive(proc.pid):
            time.sleep(0.2)
        if _group_alive(proc.pid):
            os.killpg(proc.pid, signal.SIGKILL)
        lease.release()
    assert_same_bits(tmp_path / "runs" / "two-hosts" / "bag", "step_joint_6")


def _group_alive(pgid: int) -> bool:
    try:
        os.killpg(pgid, 0)
    except ProcessLookupError:
        return False
    return True


def _bash_blocks(doc: str) -> list[str]:
    return re.findall(r"```bash\n(.*?)```", (ROOT / doc).read_text(), re.S)


def _launch_beside_controller(tmp_path: Path, launch: str, controller: str) -> None:
    """A doc's launch line and its controller's `ros2 run` line, as written, but for the
    domain (the test's own, not 42) and `ros2 run` (not on PyPI: the docs' own fallback,
    the installed executable, with the same arguments). The launch exits 0 and the bag has
    every tick of the controller's commands."""
    import shlex

    from ddarm_sim.recording.bag import read_messages
    from ddarm_sim.runs.processes import GraphProcess, claim_domain, graph_env

    lease = claim_domain()
    env = graph_env(lease.id)
    launch = launch.replace("--domain-id 42", f"--domain-id {lease.id}")
    controller = controller.replace(
        "ros2 run ddarm_control example_controller",
        "ros2_ws/install/ddarm_control/lib/ddarm_control/example_controller",
    )
    assert str(lease.id) in launch and "ros2 run" not in controller
    argv = [sys.executable, "-m", "ddarm_sim.cli", *shlex.split(launch)[1:], "--run-dir", str(tmp_path / "run")]
    run = subprocess.Popen(
        argv, cwd=tmp_path, env=env, stdout=open(tmp_path / "launch.log", "wb"), stderr=subprocess.STDOUT
    )
    node = GraphProcess(
        [str(ROOT / a) if a.startswith("ros2_ws/") else a for a in shlex.split(controller)],
        env,
        tmp_path / "controller.log",
        "controller",
    )
    try:
        code = run.wait(timeout=300)
    finally:
        node.stop()
        if run.poll() is None:
            run.kill()
        lease.release()
    assert code == 0, (tmp_path / "launch.log").read_text(errors="replace")[-3000:]
    bag = tmp_path / "run" / "bag"
    ticks = {int(m.tick) for _, _, m in read_messages(bag, {"/ddarm/joint_4/command"})}
    # every state's tick (a state re-sent while a command is late is recorded again)
    stamps = {m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for _, _, m in read_messages(bag, {"/joint_states"})}
    assert len(stamps) > 100 and ticks >= set(range(len(stamps) - 1))


@pytest.mark.ros
def test_own_controller_s_try_it_runs_as_written(tmp_path):
    """OWN_CONTROLLER.md's "Try it": terminal 1's launch and terminal 2's controller."""
    terminal_1, terminal_2 = _bash_blocks("ddarm_control/OWN_CONTROLLER.md")[:2]
    launch = next(line.split("#")[0].strip() for line in terminal_1.splitlines() if line.startswith("ddarm "))
    controller = next(line for line in terminal_2.splitlines() if line.startswith("ros2 run "))
    assert "export ROS_DOMAIN_ID=42 ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST" in terminal_2  # the test's graph_env
    _launch_beside_controller(tmp_path, launch, controller)


@pytest.mark.ros
def test_readme_s_own_controller_block_runs_as_written(tmp_path):
    """README.md's "Your own controller" block: the launch in the background, then the
    controller with the domain and discovery before it (the test's own domain instead)."""
    (block,) = re.findall(r"## Your own controller\n.*?```bash\n(.*?)```", (ROOT / "README.md").read_text(), re.S)
    lines = [line.split("#")[0].strip() for line in block.replace("\\\n", "").splitlines()]
    (launch,) = [line.removesuffix("&").strip() for line in lines if line.startswith("ddarm ")]
    (prefixed,) = [line for line in lines if "ros2 run " in line]
    environment, controller = prefixed.split("ros2 run ", 1)
    assert environment.split() == ["ROS_DOMAIN_ID=42", "ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST"]
    _launch_beside_controller(tmp_path, launch, "ros2 run " + controller)


@pytest.mark.ros
def test_own_controller_s_compare_runs_as_written(tmp_path):
    """OWN_CONTROLLER.md's `ddarm compare` line, as written, in a user's directory: the
    report and figures where its comment says."""
    import shlex

    from ddarm_sim.testing import run_cli

    (line,) = [ln.split("#")[0].strip() for ln in _bash_blocks("ddarm_control/OWN_CONTROLLER.md")[2].splitlines()]
    out = run_cli(*shlex.split(line)[1:], cwd=tmp_path)
    assert out.returncode == 0, out.stderr[-3000:]
    assert (tmp_path / "runs" / "compare" / "report.md").is_file()
    assert list((tmp_path / "runs" / "compare" / "figures").glob("*.png"))


@pytest.mark.ros
@pytest.mark.slow
def test_the_experiments_table_is_what_reproduce_all_prints_today(tmp_path):
    """ddarm_sim/ddarm_sim/experiments/README.md's command, `ddarm reproduce --all`, as
    written, in a user's directory (its report goes to report/ there): every row of the
    table the README documents is the row it prints (``make doc-paper-table`` writes it)."""
    import importlib.util

    command = "ddarm reproduce --all"
    assert f"`{command}`" in (ROOT / "ddarm_sim" / "ddarm_sim" / "experiments" / "README.md").read_text()
    out = subprocess.run(
        [sys.executable, "-m", "ddarm_sim.cli", *command.split()[1:]],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=1800,
    )
    assert out.returncode == 0, out.stderr[-3000:]
    spec = importlib.util.spec_from_file_location("doc_tables", ROOT / "ros2_ws/tools/doc_tables.py")
    tool = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(tool)
    os.environ["DDARM_REPORT"] = str(tmp_path / "report" / "README.md")
    try:
        printed = tool.paper()
    finally:
        del os.environ["DDARM_REPORT"]
    assert tool.documented("paper") == printed, "run: make doc-paper-table"


@pytest.mark.ros
def test_ros2_ws_readme_s_ros2_run_lines_start_their_nodes_as_written(tmp_path):
    """ros2_ws/README.md's `ros2 run` lines (for a real Jazzy install) with their
    arguments as written: `ros2 run PKG EXE` is the installed lib/PKG/EXE (ros2cli is not
    on PyPI), run from ros2_ws/ as the block's `cd` leaves the shell. Each node starts
    (its "ready" line) and ends cleanly on a Ctrl-C. Not run: `colcon build` (make's job)
    and `ros2 bag info` (rosbag2's CLI; `ddarm bag info` reads the same bags)."""
    import shlex

    from ddarm_sim.runs.processes import GraphProcess, claim_domain, executable_path, graph_env

    (block,) = _bash_blocks("ros2_ws/README.md")
    lines = [line.split("  #")[0].strip() for line in block.splitlines() if line.startswith("ros2 run ")]
    assert len(lines) >= 7
    lease = claim_domain()
    try:
        for k, line in enumerate(lines):
            words = shlex.split(line.replace("$PWD", str(ROOT / "ros2_ws")))
            argv = [str(executable_path(words[2], words[3])), *words[4:]]
            proc = GraphProcess(argv, graph_env(lease.id), tmp_path / f"{k}.log", words[3])
            try:
                assert proc.wait_for_output("ready", timeout=120), f"`{line}`:\n{proc.log()[-3000:]}"
            finally:
                code = proc.stop()
            assert code == 0, f"`{line}` ended {code}:\n{proc.log()[-3000:]}"
    finally:
        lease.release()


def test_readme_s_ros2_run_block_is_ros2_ws_readme_s():
    """README.md's "Nodes with `ros2 run`" block is ros2_ws/README.md's, line for line, so
    the test above runs both as written."""
    (front,) = re.findall(r"## Nodes with `ros2 run`\n.*?```bash\n(.*?)```", (ROOT / "README.md").read_text(), re.S)
    assert front == _bash_blocks("ros2_ws/README.md")[0]


def _yaml_blocks(doc: str) -> list[str]:
    return re.findall(r"```yaml\n(.*?)```", (ROOT / doc).read_text(), re.S)


def test_the_moveit_configuration_names_the_action_server_the_trajectory_node_serves():
    """The trajectories README's moveit_controllers.yaml, as written: the controller is the
    trajectory node's default `controller_name`, the action namespace is the server's, and
    the joints are the arm's, in its order (MoveIt sends goals with these names)."""
    import yaml

    from ddarm_control.graph.node_parameters import TRAJECTORY_PARAMETERS
    from ddarm_description import load_arm

    (block,) = _yaml_blocks(TRAJECTORIES)
    config = yaml.safe_load(block)["moveit_simple_controller_manager"]
    (name,) = config["controller_names"]
    default = next(p.default for p in TRAJECTORY_PARAMETERS if p.name == "controller_name")
    assert name == default
    controller = config[name]
    assert controller["type"] == "FollowJointTrajectory" and controller["action_ns"] == "follow_joint_trajectory"
    assert controller["joints"] == list(load_arm().joint_names)


@pytest.mark.ros
def test_own_controller_s_scenario_entries_run_as_written(tmp_path):
    """OWN_CONTROLLER.md's `controllers:` entries, as written, in a scenario of a user's:
    MyPd (the doc's class, saved where its class path says) on joint 4 with its option,
    computed_torque on joints 1-3; `ddarm simulate` runs it with the class's directory on
    PYTHONPATH, as the doc says it must be."""
    (cls,) = [
        code
        for code in re.findall(r"```python\n(.*?)```", (ROOT / "ddarm_control/OWN_CONTROLLER.md").read_text(), re.S)
        if "class MyPd" in code
    ]
    (entries,) = _yaml_blocks("ddarm_control/OWN_CONTROLLER.md")
    package = tmp_path / "my_package"
    package.mkdir()
    (package / "__init__.py").write_text("")
    (package / "my_module.py").write_text(cls)
    base = (ROOT / "ddarm_sim" / "scenarios" / "step_joint_4.yaml").read_text()
    (tmp_path / "mine.yaml").write_text(base + "\n" + entries)
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(tmp_path), os.environ.get("PYTHONPATH", "")]))
    out = subprocess.run(
        [sys.executable, "-m", "ddarm_sim.cli", "simulate", "mine.yaml", "--out", "runs/mine"],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert out.returncode == 0, out.stderr[-3000:]
    assert "MyPd" in (tmp_path / "runs" / "mine" / "report.md").read_text()


@pytest.mark.slow
def test_the_sweeps_readme_runs_as_written(tmp_path):
    """ddarm_sim/ddarm_sim/sweeps/README.md as a user follows it: its spec saved as
    my_sweep.yaml, its data-file and named-quantity axes loaded into it, its first
    command as written, then its cluster block on this machine:
    the scheduler on 127.0.0.1 and a free port (not 0.0.0.0:8786, the two substitutions,
    named here), one worker, the sweep given the scheduler's address. Both tables are the
    same, byte for byte, as the README says."""
    import shlex

    from ddarm_sim.runs.processes import GraphProcess
    from ddarm_sim.testing import free_port

    doc = "ddarm_sim/ddarm_sim/sweeps/README.md"
    spec, data_axes, named = _yaml_blocks(doc)
    (tmp_path / "my_sweep.yaml").write_text(spec)
    local, cluster, shipped = [
        [ln.split("#")[0].strip() for ln in b.splitlines() if ln.strip()] for b in _bash_blocks(doc)
    ]
    # the data file's axes, as written, in the spec of the README: they load (and so check)
    import yaml

    from ddarm_sim.sweeps.sweep import prepare

    varied = {**yaml.safe_load(spec), **yaml.safe_load(data_axes)}
    (tmp_path / "data_axes.yaml").write_text(yaml.safe_dump(varied))
    assert len(prepare(tmp_path / "data_axes.yaml")[2]) == 4 * 2 * 4  # points x trials
    (tmp_path / "named.yaml").write_text(yaml.safe_dump({**yaml.safe_load(spec), **yaml.safe_load(named)}))
    assert len(prepare(tmp_path / "named.yaml")[2]) == 3 * 4  # a named quantity's axis, as written
    (tmp_path / "ddarm_sim").symlink_to(ROOT / "ddarm_sim")  # a checkout's shipped sweeps, as the README runs them

    from ddarm_sim.testing import run_cli

    def ddarm(line: str) -> None:
        out = run_cli(*shlex.split(line)[1:], cwd=tmp_path, timeout=900)
        assert out.returncode == 0, f"`{line}`:\n{out.stderr[-3000:]}"

    ddarm(local[0])
    ddarm(shipped[0])
    assert (tmp_path / "runs" / "sweep-friction_offset_joint_6" / "results.csv").is_file()
    scheduler, worker, sweep = cluster
    port = str(free_port())
    address = f"127.0.0.1:{port}"
    scheduler = scheduler.replace("--host 0.0.0.0", "--host 127.0.0.1").replace("--port 8786", f"--port {port}")
    worker, sweep = (line.replace("HOST:8786", address) for line in (worker, sweep))
    assert port in scheduler and address in worker and address in sweep
    bin_dir = Path(sys.executable).parent  # "in DDArm's venv"
    processes = [
        GraphProcess(
            [str(bin_dir / w) if i == 0 else w for i, w in enumerate(shlex.split(line))],
            dict(os.environ),
            tmp_path / f"{name}.log",
            name,
        )
        for line, name in ((scheduler, "scheduler"), (worker, "worker"))
    ]
    try:
        ddarm(sweep)  # its table in the default directory, runs/sweep-<spec file>
    finally:
        for proc in processes:
            proc.stop()
    local_table = (tmp_path / "runs" / "my_sweep" / "results.csv").read_text()
    assert local_table.count("\n") == 1 + 3 * 3 * 5 * 4  # the header, then a row per trial of joint 4
    assert (tmp_path / "runs" / "sweep-my_sweep" / "results.csv").read_text() == local_table
