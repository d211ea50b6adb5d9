"""The graph's OS processes: where executables live, the environment of a run, one
process with its log (used by ``ddarm launch`` and the test fixture)."""

from __future__ import annotations

import itertools
import os
import resource
import signal
import subprocess
import tempfile
import threading
import time
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import yaml

_domain_counter = itertools.count()


def executable_path(package: str, executable: str) -> Path:
    """``ros2 run``'s lookup: <prefix of package>/lib/<package>/<executable>."""
    from ament_index_python.packages import get_package_prefix

    path = Path(get_package_prefix(package)) / "lib" / package / executable
    if not (path.is_file() and os.access(path, os.X_OK)):
        raise FileNotFoundError(f"no executable {executable!r} in {path.parent}")
    return path


#: where the domain locks live (as ROS's domain_coordinator: one lock per domain ID)
DOMAIN_LOCKS = Path(tempfile.gettempdir()) / "ddarm-domains"
#: domain IDs handed out: 1..100 (valid on Linux with Fast DDS's default ports)
DOMAIN_IDS = range(1, 101)
_leases: dict[int, DomainLease] = {}


class DomainLease:
    """A ROS_DOMAIN_ID held by this process: an exclusive lock on its file, so no two
    DDArm runs or tests on this machine (in any process) get the same domain."""

    def __init__(self, domain_id: int, handle) -> None:
        self.id = domain_id
        self._handle = handle

    def release(self) -> None:
        if self._handle is not None:
            self._handle.close()  # closing the file drops the lock
            self._handle = None
            _leases.pop(self.id, None)


def domain_for(domain_id: int | None) -> tuple[int, DomainLease | None]:
    """``domain_id``, or (None) a free one claimed with its lease (release it when done)."""
    if domain_id is not None:
        return domain_id, None
    lease = claim_domain()
    return lease.id, lease


def claim_domain() -> DomainLease:
    """A free domain ID, held until ``release()`` (or this process ends)."""
    import fcntl

    DOMAIN_LOCKS.mkdir(exist_ok=True)
    start = (os.getpid() * 7 + next(_domain_counter) * 13) % len(DOMAIN_IDS)
    for k in range(len(DOMAIN_IDS)):
        domain_id = DOMAIN_IDS[(start + k) % len(DOMAIN_IDS)]
        if domain_id in _leases:
            continue
        handle = open(DOMAIN_LOCKS / f"{domain_id}.lock", "w")
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            handle.close()
            continue
        lease = _leases[domain_id] = DomainLease(domain_id, handle)
        return lease
    raise RuntimeError(f"every domain ID {DOMAIN_IDS.start}..{DOMAIN_IDS.stop - 1} is held by another run")


def pick_domain_id() -> int:
    """A free domain ID for one test or run, held until this process ends."""
    return claim_domain().id


#: names a Fast DDS profile to use instead of config/fastdds_localhost.xml for a localhost
#: graph (one of yours must keep shared memory and data sharing off: that file says why)
LOCALHOST_PROFILE_ENV = "DDARM_LOCALHOST_PROFILE"


def localhost_profile() -> Path:
    """The Fast DDS profile of a localhost-only graph (its comment says why): the one
    ``$DDARM_LOCALHOST_PROFILE`` names, else the source tree's, or share/ddarm_sim/config's."""
    if os.environ.get(LOCALHOST_PROFILE_ENV):
        return Path(os.environ[LOCALHOST_PROFILE_ENV])
    source = Path(__file__).resolve().parents[2] / "config" / "fastdds_localhost.xml"
    if source.is_file():
        return source
    from ament_index_python.packages import get_package_share_directory

    return Path(get_package_share_directory("ddarm_sim")) / "config" / "fastdds_localhost.xml"


def graph_env(domain_id: int, localhost_only: bool = True) -> dict[str, str]:
    """The environment of a graph's processes. Localhost only, with Fast DDS (the
    default RMW): discovery and data over UDP on the loopback and no shared memory
    (config/fastdds_localhost.xml); otherwise ROS's LOCALHOST range. ``localhost_only``
    False: ROS's SUBNET range, with the shell's Fast DDS profile."""
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(domain_id)
    env.setdefault("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST" if localhost_only else "SUBNET"
    if localhost_only and env["RMW_IMPLEMENTATION"] == "rmw_fastrtps_cpp":
        env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "SYSTEM_DEFAULT"  # the profile decides
        env["FASTRTPS_DEFAULT_PROFILES_FILE"] = str(localhost_profile())
        env["RMW_FASTRTPS_USE_QOS_FROM_XML"] = "1"
    env["PYTHONUNBUFFERED"] = "1"
    return env


#: what rcl and rmw_fastrtps read from the environment as a participant is made (of graph_env's)
PARTICIPANT_VARIABLES = (
    "ROS_AUTOMATIC_DISCOVERY_RANGE",
    "FASTRTPS_DEFAULT_PROFILES_FILE",
    "RMW_FASTRTPS_USE_QOS_FROM_XML",
)


@contextmanager
def participant_env(env: Mapping[str, str]) -> Iterator[None]:
    """While the block runs, this process's environment has ``env``'s PARTICIPANT_VARIABLES
    (status_watch.graph_node makes its participant in it)."""
    previous = {k: os.environ.get(k) for k in PARTICIPANT_VARIABLES}
    for k in PARTICIPANT_VARIABLES:
        if k in env:
            os.environ[k] = env[k]
        else:
            os.environ.pop(k, None)
    try:
        yield
    finally:
        for k, v in previous.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def params_file(node_params: dict[str, dict[str, Any]], directory: Path) -> Path:
    """A ROS 2 parameters file: ``<node>: ros__parameters: {...}``."""
    fd, name = tempfile.mkstemp(suffix=".yaml", dir=directory)
    with os.fdopen(fd, "w") as f:
        yaml.safe_dump({node: {"ros__parameters": p} for node, p in node_params.items()}, f)
    return Path(name)


def _die_with_parent(parent: int):
    """For Popen's preexec_fn: the child gets SIGTERM when the process that started it
    dies, however it dies (SIGKILL, the OOM killer): no node outlives its launcher
    (Linux prctl PR_SET_PDEATHSIG; elsewhere nothing is set)."""

    def arm() -> None:
        try:
            import ctypes

            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
        except (OSError, AttributeError):
            return
        if os.getppid() != parent:  # the parent died before prctl
            os.kill(os.getpid(), signal.SIGTERM)

    return arm


class GraphProcess:
    """One OS process of the graph, its output in a log file. It ends when the process
    that started it dies; its resource use is read when it is reaped (``cpu_s``)."""

    def __init__(self, argv: list[str], env: dict[str, str], log_path: Path | None, name: str) -> None:
        """``log_path`` None: the output goes to this process's own stdout and stderr."""
        self.name = name
        self.log_path = log_path
        self.rusage: resource.struct_rusage | None = None
        self.cpu_at_mark: float | None = None
        self._reap_lock = threading.Lock()
        self._log = open(log_path, "wb") if log_path is not None else None
        self.proc = subprocess.Popen(
            argv,
            env=env,
            stdout=self._log,
            stderr=subprocess.STDOUT if self._log else None,
            stdin=subprocess.DEVNULL,
            start_new_session=True,
            preexec_fn=_die_with_parent(os.getpid()),
        )

    @property
    def pid(self) -> int:
        return self.proc.pid

    @property
    def returncode(self) -> int | None:
        return self.proc.returncode

    def alive(self) -> bool:
        # one caller at a time: the launcher's loop and its log-relay thread both ask; had
        # one reaped the process and not yet stored its status, the other's wait4 failed
        # and Popen.poll() then made the status up as 0 (a killed plant seen as a clean end)
        with self._reap_lock:
            if self.proc.returncode is not None:
                return False
            try:
                pid, status, rusage = os.wait4(self.proc.pid, os.WNOHANG)
            except ChildProcessError:  # reaped outside this object (Popen.wait)
                return self.proc.poll() is None
            if pid == 0:
                return True
            self.proc.returncode = os.waitstatus_to_exitcode(status)
            self.rusage = rusage
            return False

    @property
    def cpu_s(self) -> float | None:
        """User + system CPU time of the process, once it has ended."""
        return None if self.rusage is None else self.rusage.ru_utime + self.rusage.ru_stime

    def mark_cpu(self) -> float | None:
        """Note the CPU time used so far (Linux's /proc/<pid>/stat; elsewhere none), and
        return it: ``cpu_since_mark`` is then the run's own, without the set-up before."""
        try:
            fields = Path(f"/proc/{self.pid}/stat").read_text().rsplit(")", 1)[1].split()
            self.cpu_at_mark = (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")  # utime, stime
        except (OSError, ValueError, IndexError):
            self.cpu_at_mark = None
        return self.cpu_at_mark

    @property
    def cpu_since_mark(self) -> float | None:
        """CPU time from ``mark_cpu`` to the process's end."""
        end = self.cpu_s
        return None if end is None or self.cpu_at_mark is None else end - self.cpu_at_mark

    def wait(self, timeout: float) -> bool:
        """True when the process ended within ``timeout`` seconds."""
        deadline = time.monotonic() + timeout
        while self.alive():
            if time.monotonic() > deadline:
                return False
            time.sleep(0.02)
        return True

    def log(self) -> str:
        if self._log is None or self.log_path is None:
            return ""
        if not self._log.closed:
            self._log.flush()
        return self.log_path.read_text(errors="replace")

    def follow_log(self, on_line: Callable[[str], None]) -> None:
        """Each line of its log as it is written, until the process has ended and every
        line is read. Reads only what was appended since the last look (a 1 h run's log
        is long)."""
        pos, partial = 0, b""
        while True:
            try:
                with open(self.log_path or "", "rb") as f:
                    f.seek(pos)
                    chunk = f.read()
            except OSError:  # not written yet, or the run directory is gone
                if not self.alive():
                    return
                time.sleep(0.1)
                continue
            pos += len(chunk)
            data = partial + chunk
            complete, _, partial = data.rpartition(b"\n")
            ended = not self.alive() and not chunk
            if ended:
                complete, partial = data, b""
            for line in complete.decode(errors="replace").splitlines():
                on_line(line)
            if ended:
                return
            time.sleep(0.1)

    def wait_for_output(self, text: str, timeout: float = 60.0) -> bool:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if text in self.log():
                return True
            if not self.alive():
                return text in self.log()
            time.sleep(0.05)
        return False

    def signal(self, sig: int) -> None:
        if self.alive():
            try:
                os.killpg(self.proc.pid, sig)
            except ProcessLookupError:  # it ended between the check and the signal
                pass

    def stop(self, timeout: float = 5.0) -> int:
        """SIGINT, then SIGTERM, then SIGKILL, ``timeout`` seconds apart; the exit code."""
        stop_all([self], timeout)
        if self._log is not None:
            self._log.close()
        return self.proc.returncode


def stop_all(procs: list[GraphProcess], timeout: float = 10.0) -> None:
    """Stop processes together: SIGINT to all, then SIGTERM to those still running after
    ``timeout`` seconds (one deadline for all), then SIGKILL after as long again (as ros2
    launch's sigterm and sigkill timeouts). Each SIGINT and SIGTERM is followed by
    SIGCONT (as systemd does), so a stopped process (SIGSTOP, Ctrl-Z) handles it now
    instead of waiting for the SIGKILL."""
    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGKILL):
        running = [p for p in procs if p.alive()]
        if not running:
            return
        for p in running:
            p.signal(sig)
            if sig != signal.SIGKILL:
                p.signal(signal.SIGCONT)
        deadline = time.monotonic() + timeout
        while any(p.alive() for p in running) and time.monotonic() < deadline:
            time.sleep(0.02)


def dump_stacks(procs: list[GraphProcess], signum: int) -> None:
    """Every live process writes its threads' Python stacks to its log on ``signum`` (the
    nodes' STACK_DUMP_SIGNAL; a stopped one when it is continued, at the shutdown)."""
    for proc in procs:
        if proc.alive():
            proc.signal(signum)
    time.sleep(1.0)
