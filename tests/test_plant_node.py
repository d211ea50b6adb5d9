"""The plant node between real processes: stamps, lockstep, fault, determinism."""

from __future__ import annotations

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from sensor_msgs.msg import JointState

from ddarm_control.graph.topics import RECORDER_PROGRESS, command_topic, progress_qos, status_topic, tick_qos
from ddarm_description.params import load_arm_params
from ddarm_msgs.msg import JointCommand
from ddarm_sim.nodes.conversions import stamp, stamp_to_ns
from ddarm_sim.plant.plant import Plant, PlantConfig

pytestmark = pytest.mark.ros
PARAMS = load_arm_params()
PERIOD_NS = 1_000_000


class Driver:
    """Plays the six servos from the test process: one command per joint per tick."""

    def __init__(self, domain, joints=PARAMS.joint_names):
        self.probe = domain.probe
        self.states = self.probe.subscribe(JointState, "/joint_states", tick_qos())
        self.pubs = {
            j: self.probe.node.create_publisher(JointCommand, command_topic(j), tick_qos()) for j in PARAMS.joint_names
        }
        self.joints = joints

    def latest_tick(self) -> int:
        return max((stamp_to_ns(s.header.stamp) // PERIOD_NS for s in self.states), default=-1)

    def wait_tick(self, k: int, timeout: float = 30.0) -> bool:
        return self.probe.spin_until(lambda: self.latest_tick() >= k, timeout)

    def send(self, k: int, u: np.ndarray) -> None:
        for j in self.joints:
            i = PARAMS.index(j)
            self.pubs[j].publish(JointCommand(joint_name=j, tick=k, voltage=float(u[i]), header=_header(k)))

    def advance(self, k: int, u: np.ndarray, timeout: float = 30.0) -> bool:
        """Send tick k's commands, re-sending (duplicates are ignored) until tick k+1 comes."""
        deadline = self.probe.node.get_clock().now().nanoseconds + int(timeout * 1e9)
        while self.probe.node.get_clock().now().nanoseconds < deadline:
            self.send(k, u)
            if self.wait_tick(k + 1, timeout=0.5):
                return True
        return False

    def state_at(self, k: int) -> JointState:
        return next(s for s in reversed(self.states) if stamp_to_ns(s.header.stamp) == k * PERIOD_NS)


def _header(k):
    from std_msgs.msg import Header

    return Header(stamp=stamp(k, PERIOD_NS))


def voltages(n: int) -> np.ndarray:
    rng = np.random.default_rng(42)
    return rng.uniform(-1.0, 1.0, size=(n, 6)) * PARAMS.input_limit * 0.2


def run_through_node(domain, u: np.ndarray) -> np.ndarray:
    plant = domain.start("ddarm_sim", "plant", params={"fault_timeout_s": 30.0})
    assert plant.wait_for_output("plant ready")
    drv = Driver(domain)
    assert drv.wait_tick(0)
    out = [np.array(drv.state_at(0).position)]
    for k, uk in enumerate(u):
        assert drv.advance(k, uk), f"plant did not advance past tick {k}"
        out.append(np.array(drv.state_at(k + 1).position))
    plant.stop()
    return np.array(out)


def test_joint_states_are_stamped_with_simulated_time(ros_domain):
    ros_domain.start("ddarm_sim", "plant")
    drv = Driver(ros_domain)
    assert drv.wait_tick(0)
    for k in range(20):
        assert drv.advance(k, np.zeros(6))
    stamps = sorted({stamp_to_ns(s.header.stamp) for s in drv.states})
    assert stamps == [k * PERIOD_NS for k in range(21)]
    s = drv.state_at(20)
    assert list(s.name) == list(PARAMS.joint_names) and len(s.position) == 6


def test_lockstep_waits_for_every_joint_then_declares_the_fault(ros_domain):
    ros_domain.start("ddarm_sim", "plant", params={"fault_timeout_s": 2.0})
    status = ros_domain.probe.subscribe(DiagnosticArray, status_topic("plant"))
    drv = Driver(ros_domain, joints=[j for j in PARAMS.joint_names if j != "joint_3"])
    full = Driver.__new__(Driver)
    full.__dict__.update(drv.__dict__, joints=PARAMS.joint_names)
    assert drv.wait_tick(0)
    assert full.advance(0, np.zeros(6))  # tick 0 complete: the run has started
    from rosgraph_msgs.msg import Clock

    clocks = ros_domain.probe.subscribe(Clock, "/clock")
    drv.send(1, np.zeros(6))  # joint_3 missing for tick 1
    ros_domain.probe.spin_for(1.0)
    assert drv.latest_tick() == 1, "the plant advanced without joint_3's command"
    # while it waits, the plant re-sends tick 1's state and its /clock (best effort: the
    # first of each may have been lost, and a trajectory node's next window waits for it)
    assert sum(stamp_to_ns(c.clock) == PERIOD_NS for c in clocks) >= 2
    assert sum(stamp_to_ns(s.header.stamp) == PERIOD_NS for s in drv.states) >= 2
    assert drv.wait_tick(2, timeout=30.0), "the plant never declared the fault"
    faults = [st for arr in status for st in arr.status if st.level == b"\x02"]
    assert any("joint_3" in st.message and "u = 0" in st.message for st in faults)
    assert drv.advance(2, np.zeros(6))  # the graph goes on: joint_3 stays faulted


def test_a_recorded_run_holds_the_plant_until_the_recorder_reports_progress(ros_domain):
    """recorder_window_ticks: the plant never publishes a tick more than the window ahead of
    the latest /joint_states the recorder says it has written (here the test plays the
    recorder), and goes on as soon as the progress comes."""
    from builtin_interfaces.msg import Time
    from rosgraph_msgs.msg import Clock

    ros_domain.start("ddarm_sim", "plant", params={"recorder_window_ticks": 5, "fault_timeout_s": 30.0})
    progress = ros_domain.probe.node.create_publisher(Clock, RECORDER_PROGRESS, progress_qos())
    drv = Driver(ros_domain)
    assert drv.wait_tick(0)
    for k in range(5):
        assert drv.advance(k, np.zeros(6))  # ticks 1..5: within 5 of tick 0
    drv.send(5, np.zeros(6))  # tick 5 complete; tick 6 would be 6 ahead
    ros_domain.probe.spin_for(2.0)
    assert drv.latest_tick() == 5, "the plant ran past its window ahead of the recorder"
    assert ros_domain.probe.wait_for_subscribers(progress)
    progress.publish(Clock(clock=Time(sec=0, nanosec=3 * PERIOD_NS)))  # the recorder has tick 3
    assert drv.wait_tick(6, timeout=30.0), "the progress did not release the plant"
    assert drv.advance(6, np.zeros(6)) and drv.advance(7, np.zeros(6))  # up to 3 + 5
    drv.send(8, np.zeros(6))
    ros_domain.probe.spin_for(1.0)
    assert drv.latest_tick() == 8


def test_same_commands_give_bit_identical_states_equal_to_in_process(ros_domain, tmp_path):
    u = voltages(60)
    first = run_through_node(ros_domain, u)
    ros_domain.close()
    from ddarm_sim.testing import RosDomain

    second_domain = RosDomain(tmp_path / "second") if (tmp_path / "second").mkdir() is None else None
    try:
        second = run_through_node(second_domain, u)
    finally:
        second_domain.close()
    plant = Plant(PARAMS, PlantConfig())
    expected = [plant.measure().position] + [plant.step(uk).position for uk in u]
    np.testing.assert_array_equal(first, second)
    np.testing.assert_array_equal(first, np.array(expected))


def test_a_realtime_plant_takes_the_commands_dds_holds_at_its_period(ros_domain):
    """Realtime, the commands of a controller in another process are taken at the plant's
    period (``when_asked``: no wake-up per command), and applied: the drive state shows
    each joint's voltage, none faulted."""
    from ddarm_msgs.msg import DriveState

    ros_domain.start("ddarm_sim", "plant", params={"mode": "realtime", "control_rate_hz": 100.0})
    drive = ros_domain.probe.subscribe(DriveState, "/ddarm/drive_state", tick_qos())
    controller = Driver(ros_domain)
    u = np.linspace(0.1, 0.6, 6)

    def applied() -> bool:
        controller.send(max(controller.latest_tick(), 0), u)
        return any(not any(d.faulted) and np.allclose(d.voltage, u) for d in drive)

    assert ros_domain.probe.spin_until(applied, 60)


def test_realtime_mode_advances_on_the_wall_clock_and_faults_missing_commands(ros_domain):
    ros_domain.start("ddarm_sim", "plant", params={"mode": "realtime", "control_rate_hz": 100.0})
    states = ros_domain.probe.subscribe(JointState, "/joint_states", tick_qos())
    from ddarm_msgs.msg import DriveState

    drive = ros_domain.probe.subscribe(DriveState, "/ddarm/drive_state", tick_qos())
    assert ros_domain.probe.spin_until(lambda: len({stamp_to_ns(s.header.stamp) for s in states}) >= 10, 60)
    ticks = sorted({stamp_to_ns(s.header.stamp) // 10_000_000 for s in states})
    assert ticks[-1] > ticks[0]  # no command needed to advance
    assert ros_domain.probe.spin_until(lambda: any(all(d.faulted) for d in drive), 30)
    assert all(v == 0.0 for d in drive if all(d.faulted) for v in d.voltage)  # safe input


def test_a_plant_that_joins_after_the_recorder_s_refusals_still_hears_it_recording(ros_domain, tmp_path):
    """A recording plant holds tick 0 until the recorder's latched status says it records;
    it keeps only the latest status (depth 1). A recorder that refused input after saying
    so (junk on /clock, as from a fuzzer) has a refusal as its latest status, and the
    plant, joining then, must still start: every status after "recording" says it too."""
    from rosgraph_msgs.msg import Clock

    rec = ros_domain.start(
        "ddarm_sim",
        "recorder",
        params={
            "output": str(tmp_path / "bag"),
            "topics": ["/joint_states:sensor_msgs/msg/JointState", "/clock:rosgraph_msgs/msg/Clock"],
            "all_topics": False,
            "ready_topics": ["/joint_states"],
            "tick_topics": ["/joint_states"],
            "sim_time": True,
        },
    )
    assert rec.wait_for_output("recorder ready")
    probe = ros_domain.probe
    js = probe.node.create_publisher(JointState, "/joint_states", tick_qos())
    junk = probe.node.create_publisher(Clock, "/clock", tick_qos())
    assert probe.wait_for_subscribers(js) and probe.wait_for_subscribers(junk)
    for _ in range(100):  # best effort: again until it is through
        js.publish(JointState(name=list(PARAMS.joint_names), position=[0.0] * 6))
        if rec.wait_for_output("recording", 0.2):
            break
    for _ in range(100):  # a /clock 100 s away from the recorder's: refused, three times
        junk.publish(Clock(clock=stamp(100_000, PERIOD_NS)))
        if rec.log().count("refused /clock (stamp") >= 3:
            break
        probe.spin_for(0.05)
    assert rec.log().count("refused /clock (stamp") >= 3, rec.log()
    ros_domain.start("ddarm_sim", "plant", params={"wait_for_recorder": True, "fault_timeout_s": 30.0})
    drv = Driver(ros_domain)
    assert drv.wait_tick(0)
    assert drv.advance(0, np.zeros(6)), "the plant never heard the recorder recording"
