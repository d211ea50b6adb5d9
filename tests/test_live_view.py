"""The live view (``ros2 run ddarm_sim foxglove_view``) beside a launched, recorded run,
with Foxglove WebSocket clients subscribed the whole run (the ``websockets`` package with
the protocol by hand, and Foxglove's own @foxglove/ws-protocol run by node): a client gets the graph's topics as Foxglove would (ros2msg
schemas, cdr bytes that rclpy reads back), /joint_states at the view's rate by its stamps
and equal to the bag's states of the same ticks, the reference of each on the view's own
channel, the latched /robot_description although it subscribed after it was sent; a
second client that never reads changes nothing, nor does junk a client sends; the run's bits and bag are
``ddarm simulate``'s, as without a viewer. ``ddarm launch --view`` prints the address
and the app's link (the SDK's own), ``ddarm replay --view`` serves a bag the same way,
and the shipped layout is the one graph/view.py builds, naming only served topics."""

from __future__ import annotations

import asyncio
import base64
import json
import re
import shutil
import subprocess
import threading
from pathlib import Path

import pytest

from ddarm_sim.graph.view import REFERENCE_CHANNEL
from ddarm_sim.runs.processes import executable_path
from ddarm_sim.testing import assert_same_bits, free_port, launch_beside, scenario_variant

pytestmark = pytest.mark.ros
TOPICS = ("/joint_states", "/robot_description", "/tf", "/tf_static", REFERENCE_CHANNEL)
LATE = "/robot_description"  # subscribed once the run is well under way


#: what a broken or hostile client may send: not JSON, an unknown op, an unknown binary
#: opcode, a subscribe without its field, a publish the server offers no capability for
JUNK = ("not json", json.dumps({"op": "nonsense"}), b"\x99garbage", json.dumps({"op": "subscribe"}), b"\x01\x07")


def sdk_subprotocol() -> str:
    """The WebSocket subprotocol the installed foxglove-sdk's server accepts, read from the
    SDK's own server test (0.30.3: foxglove.sdk.v1; it refuses ws-protocol's older
    foxglove.websocket.v1, whose messages are the same)."""
    import foxglove

    test = Path(foxglove.__file__).parent / "tests" / "test_server.py"
    return re.search(r"Sec-WebSocket-Protocol: ([\w.]+)", test.read_text()).group(1)


class Viewer(threading.Thread):
    """A Foxglove client: connects (retrying while the server starts), subscribes to
    TOPICS once advertised, keeps each message's bytes until the server goes away."""

    def __init__(self, port: int, reads: bool = True, junk: bool = False, after: threading.Event | None = None) -> None:
        """``reads`` False: a stalled browser, which subscribes to /joint_states, then
        never reads a frame (its receive queue of one frame fills; TCP pushes back).
        ``junk``: once subscribed, it sends JUNK (the server answers each with a status
        and goes on serving it). ``after``: it connects only once that is set (a browser
        opened late); ``tenth``: set when it has had ten states."""
        super().__init__(daemon=True)
        self.port, self.reads, self.junk, self.after = port, reads, junk, after
        self.tenth = threading.Event()
        self.statuses: list[str] = []
        self.channels: dict[str, dict] = {}
        self.advertised: set[str] = set()
        self.messages: dict[str, list[tuple[int, bytes]]] = {t: [] for t in TOPICS}
        self.stop = threading.Event()

    def run(self) -> None:
        asyncio.run(self._run())

    async def _run(self) -> None:
        import websockets

        while self.after is not None and not self.after.wait(0.1):
            if self.stop.is_set():
                return
        for _ in range(300):
            try:
                ws = await websockets.connect(
                    f"ws://127.0.0.1:{self.port}",
                    subprotocols=[sdk_subprotocol()],
                    max_queue=None if self.reads else 1,
                )
                break
            except OSError:
                await asyncio.sleep(0.1)
        else:
            return
        ids: dict[int, str] = {}
        async with ws:
            while not self.stop.is_set():
                try:
                    frame = await asyncio.wait_for(ws.recv(), 0.5)
                except TimeoutError:
                    continue
                except websockets.ConnectionClosed:
                    return
                if isinstance(frame, str):
                    data = json.loads(frame)
                    if data["op"] == "status":
                        self.statuses.append(data["message"])
                    if data["op"] != "advertise":
                        continue
                    self.advertised.update(c["topic"] for c in data["channels"])
                    if ids:
                        continue
                    self.channels.update({c["topic"]: c for c in data["channels"] if c["topic"] in TOPICS})
                    if not self.reads and "/joint_states" in self.channels:
                        await asyncio.sleep(0.5)
                        sub = {"id": 1, "channelId": self.channels["/joint_states"]["id"]}
                        await ws.send(json.dumps({"op": "subscribe", "subscriptions": [sub]}))
                        self.stop.wait()  # and never reads again
                        return
                    if len(self.channels) == len(TOPICS):
                        # ASSUMPTION: a subscription sent the instant a channel is advertised
                        # can reach the SDK's server before it takes one ("unknown channel"):
                        # a browser's panel subscribes later; so does this client
                        await asyncio.sleep(0.5)
                        ids = {i: t for i, t in enumerate(TOPICS, start=1)}
                        subs = [{"id": i, "channelId": self.channels[t]["id"]} for i, t in ids.items() if t != LATE]
                        await ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
                        for junk in JUNK if self.junk else ():
                            await ws.send(junk)
                elif frame[0] == 1:  # message data: subscription id, log time, payload
                    sub = int.from_bytes(frame[1:5], "little")
                    self.messages[ids[sub]].append((int.from_bytes(frame[5:13], "little"), frame[13:]))
                    if ids[sub] == "/joint_states" and len(self.messages["/joint_states"]) == 10:
                        self.tenth.set()
                        # long after the state publisher sent it: only the view's copy can come
                        late = [{"id": TOPICS.index(LATE) + 1, "channelId": self.channels[LATE]["id"]}]
                        await ws.send(json.dumps({"op": "subscribe", "subscriptions": late}))


def test_a_live_viewer_sees_the_run_at_its_rate_and_changes_no_bit(tmp_path):
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import JointState

    # ASSUMPTION: 3 s of simulated time outlast the view's discovery (every 0.2 s here) and
    # the client's subscription, however slow the machine (the run waits for neither)
    path = scenario_variant(tmp_path, "feedforward_joint_4_full", "viewed", duration_s=3.0)  # a moving reference
    port = free_port()
    viewer, stalled = Viewer(port, junk=True), Viewer(port, reads=False)
    late = Viewer(port, after=viewer.tenth)  # connects once the first has had ten states
    for client in (viewer, stalled, late):
        client.start()
    view = [str(executable_path("ddarm_sim", "foxglove_view")), "--ros-args", "-p", f"port:={port}"]
    view += ["-p", "discovery_period_s:=0.2"]
    try:
        result, log, _ = launch_beside(tmp_path, path, "composed", view, "foxglove view ready", "view")
    finally:
        for client in (viewer, stalled, late):
            client.stop.set()
            client.join(10)
    assert result.coverage is not None and result.coverage.complete, result.coverage
    assert "/joint_states" in stalled.channels  # it was there, subscribed, and never read
    assert len(viewer.statuses) >= len(JUNK) - 1, viewer.statuses  # the junk refused, said, and served on
    assert_same_bits(result.bag, path)  # two viewers connected, one stalled: nothing changes
    js = viewer.messages["/joint_states"]
    assert len(js) >= 10, (len(js), log[-2000:])
    assert viewer.channels["/joint_states"]["schemaEncoding"] == "ros2msg"
    stamps = [t for t, _ in js]
    # at most one in each 20 ms of simulated time (50 Hz; the first at or after each 20 ms)
    assert len({t // 20_000_000 for t in stamps}) == len(stamps) == len(set(stamps)), stamps
    state = deserialize_message(js[-1][1], JointState)  # cdr, as in a bag
    assert len(state.position) == 6 and state.header.stamp.sec * 10**9 + state.header.stamp.nanosec == stamps[-1]
    # sent long before the viewer subscribed to it (latched), and sent again to it
    assert len(viewer.messages["/robot_description"]) >= 1
    assert b"<robot" in viewer.messages["/robot_description"][0][1]
    assert_states_are_the_bags(viewer, result.bag)
    # a client that connected late, long after the state publisher sent them: both latched ones
    assert late.messages["/robot_description"] and late.messages["/tf_static"], sorted(late.channels)


def assert_states_are_the_bags(viewer, bag) -> None:
    """Each /joint_states the viewer got is the bag's state of that tick, and the view's
    reference of that tick is the reference the bag's tape has there (``viewer``: anything
    with ``messages``, topic -> [(log time, bytes)])."""
    import numpy as np
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import JointState

    from ddarm_sim.analysis.bag_tape import bag_to_tape

    tape = bag_to_tape(bag)
    rows = {int(round(t * 1e9)): k for k, t in enumerate(tape.time_s)}
    states = viewer.messages["/joint_states"]
    references = dict(viewer.messages[REFERENCE_CHANNEL])
    assert states and len(references) >= len(states) - 1, (len(states), len(references))
    for stamp, data in states:
        np.testing.assert_array_equal(deserialize_message(data, JointState).position, tape.position[rows[stamp]])
    assert len({tape.reference_position[rows[t]].tobytes() for t in references}) > 1  # it moves: a check
    for stamp, data in references.items():
        np.testing.assert_array_equal(
            deserialize_message(data, JointState).position, tape.reference_position[rows[stamp]]
        )


def test_ddarm_launch_view_starts_the_view_beside_the_run_and_says_where(tmp_path):
    """``Launcher(view_port=...)`` (``ddarm launch --view``): the view process runs beside
    the graph, its address printed, and the run's bits are simulate's (what a client gets
    from it: the test above)."""
    import io

    from ddarm_sim.runs.launch import Launcher
    from ddarm_sim.runs.processes import claim_domain
    from ddarm_sim.testing import SAME_BITS

    path = scenario_variant(tmp_path, "feedforward_joint_4_full", "viewed", duration_s=0.5)
    port = free_port()
    lease = claim_domain()
    out = io.StringIO()
    try:
        result = Launcher(
            path, tmp_path / "run", quiet=True, domain_id=lease.id, out=out, view_port=port, node_params=SAME_BITS
        ).run()
    finally:
        lease.release()
    assert result.exit_code == 0, out.getvalue()[-2000:]
    assert f"live view: ws://127.0.0.1:{port}" in out.getvalue()
    view_log = (tmp_path / "run" / "logs" / "foxglove_view.log").read_text()
    assert f"foxglove view ready: ws://127.0.0.1:{port}" in view_log
    # the app's link the launcher prints is the one the SDK's server gives (in the view's log)
    printed = re.search(r"in Foxglove: (\S+)", out.getvalue()).group(1)
    assert re.search(r"or (https://\S+);", view_log).group(1) == printed
    assert_same_bits(result.bag, path)
    replayed_as_viewed(tmp_path, result.bag)


def replayed_as_viewed(tmp_path, bag) -> None:
    """``ddarm replay BAG --view PORT``: the replay plays once the client has subscribed, and
    the client gets the bag's states of the same ticks, from the bag's start."""
    import os
    import subprocess
    import sys

    from ddarm_sim.runs.processes import claim_domain, graph_env

    port = free_port()
    viewer = Viewer(port)
    viewer.start()
    lease = claim_domain()
    try:
        argv = [sys.executable, "-m", "ddarm_sim.cli", "replay", str(bag), "--view", str(port), "--rate", "0.5"]
        out = subprocess.run(argv, env=graph_env(lease.id), capture_output=True, text=True, timeout=180)
    finally:
        lease.release()
        viewer.stop.set()
        viewer.join(10)
    assert out.returncode == 0, out.stdout[-2000:] + out.stderr[-2000:]
    assert f"[replay] live view: ws://127.0.0.1:{port}" in out.stdout
    assert "for a Foxglove client" in out.stdout and "playing anyway" not in out.stdout, out.stdout
    # it played once the client had subscribed: every state of the bag at the view's rate
    assert len(viewer.messages["/joint_states"]) >= 20, out.stdout[-2000:]
    assert_states_are_the_bags(viewer, bag)
    assert os.path.isdir(bag)


def test_the_shipped_layout_is_the_built_one_and_names_only_served_topics(tmp_path):
    """ddarm_sim/foxglove/ddarm_layout.json is graph/view.py's layout (``make
    view-layout``), and every topic its panels read is one the view serves beside a run
    (the topic of each plotted path, the URDF layer's)."""
    from ddarm_sim.graph.view import layout_file, layout_json

    text = layout_file().read_text()
    assert text == layout_json(), "run: make view-layout"
    read = set(re.findall(r'"value": "(/[^.\[]+)', text)) | set(re.findall(r'"topic": "(/[^"]+)"', text))
    assert {"/joint_states", REFERENCE_CHANNEL, "/robot_description", "/ddarm/joint_4/command"} <= read
    port = free_port()
    viewer = Viewer(port)
    viewer.start()
    path = scenario_variant(tmp_path, "step_joint_4", "viewed", duration_s=2.0)
    view = [str(executable_path("ddarm_sim", "foxglove_view")), "--ros-args", "-p", f"port:={port}"]
    view += ["-p", "discovery_period_s:=0.2"]
    try:
        launch_beside(tmp_path, path, "container", view, "foxglove view ready", "view")
    finally:
        viewer.stop.set()
        viewer.join(10)
    assert read <= viewer.advertised, sorted(read - viewer.advertised)


CLIENT = Path(__file__).with_name("foxglove_client")  # Foxglove's own protocol client


@pytest.mark.skipif(
    shutil.which("node") is None or not (CLIENT / "node_modules").is_dir(),
    reason="needs node and tests/foxglove_client installed (make test does it where npm is)",
)
def test_foxglove_s_own_client_gets_the_servers_info_topics_the_bags_states_and_late_latched_ones(tmp_path):
    """tests/foxglove_client/client.mjs (@foxglove/ws-protocol, run by node) beside a
    launched run: the server's info and the graph's topics advertised, /joint_states
    subscribed at once and equal to the bag's states of the same ticks (with the view's
    references), /robot_description and /tf_static subscribed late and still received."""

    class Seen:
        messages: dict[str, list[tuple[int, bytes]]] = {}

    port = free_port()
    out = tmp_path / "client.jsonl"
    argv = ["node", str(CLIENT / "client.mjs"), f"ws://127.0.0.1:{port}", f"/joint_states,{REFERENCE_CHANNEL}"]
    argv += ["/robot_description,/tf_static", sdk_subprotocol()]
    client = subprocess.Popen(argv, stdout=open(out, "wb"), stderr=subprocess.STDOUT)
    path = scenario_variant(tmp_path, "feedforward_joint_4_full", "viewed", duration_s=2.0)
    view = [str(executable_path("ddarm_sim", "foxglove_view")), "--ros-args", "-p", f"port:={port}"]
    view += ["-p", "discovery_period_s:=0.2"]
    try:
        result, _, _ = launch_beside(tmp_path, path, "composed", view, "foxglove view ready", "view")
        client.wait(30)  # it ends when the view goes away with the run
    finally:
        if client.poll() is None:
            client.kill()
    lines = out.read_text().splitlines()
    events = [json.loads(line) for line in lines if line.startswith("{")]
    assert [e["name"] for e in events if e["op"] == "serverInfo"] == ["ddarm"], lines[-20:]
    advertised = {t for e in events if e["op"] == "advertise" for t in e["topics"]}
    assert {"/joint_states", REFERENCE_CHANNEL, "/robot_description", "/tf_static", "/tf"} <= advertised
    seen = Seen()
    for e in events:
        if e["op"] == "message":
            seen.messages.setdefault(e["topic"], []).append((int(e["logTime"]), base64.b64decode(e["data"])))
    assert len(seen.messages.get("/joint_states", ())) >= 10, lines[-20:]
    assert_states_are_the_bags(seen, result.bag)
    assert b"<robot" in seen.messages["/robot_description"][0][1]
    assert seen.messages["/tf_static"], "a late subscriber of /tf_static got nothing"
