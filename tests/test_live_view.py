"""The live view (``ros2 run ddarm_sim foxglove_view``) beside a launched, recorded run,
with a Foxglove WebSocket client (the ``websockets`` package, the protocol by hand)
subscribed the whole run: the client gets the graph's topics as Foxglove would (ros2msg
schemas, cdr bytes that rclpy reads back), /joint_states at the view's rate by its stamps,
the latched /robot_description although it subscribed after it was sent, and the run's
bits and bag are ``ddarm simulate``'s, as without a viewer."""

from __future__ import annotations

import asyncio
import json
import threading

import pytest

from ddarm_sim.runs.processes import executable_path
from ddarm_sim.testing import assert_same_bits, free_port, launch_beside, scenario_variant

pytestmark = pytest.mark.ros
TOPICS = ("/joint_states", "/robot_description", "/tf")
LATE = "/robot_description"  # subscribed once the run is well under way


class Viewer(threading.Thread):
    """A Foxglove client: connects (retrying while the server starts), subscribes to
    TOPICS once advertised, keeps each message's bytes until the server goes away."""

    def __init__(self, port: int) -> None:
        super().__init__(daemon=True)
        self.port = port
        self.channels: dict[str, dict] = {}
        self.messages: dict[str, list[tuple[int, bytes]]] = {t: [] for t in TOPICS}
        self.stop = threading.Event()

    def run(self) -> None:
        asyncio.run(self._run())

    async def _run(self) -> None:
        import websockets

        for _ in range(300):
            try:
                ws = await websockets.connect(
                    f"ws://127.0.0.1:{self.port}", subprotocols=["foxglove.sdk.v1", "foxglove.websocket.v1"]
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
                    if data["op"] != "advertise" or ids:
                        continue
                    self.channels.update({c["topic"]: c for c in data["channels"] if c["topic"] in TOPICS})
                    if len(self.channels) == len(TOPICS):
                        # ASSUMPTION: a subscription sent the instant a channel is advertised
                        # can reach the SDK's server before it takes one ("unknown channel"):
                        # a browser's panel subscribes later; so does this client
                        await asyncio.sleep(0.5)
                        ids = {i: t for i, t in enumerate(TOPICS, start=1)}
                        subs = [{"id": i, "channelId": self.channels[t]["id"]} for i, t in ids.items() if t != LATE]
                        await ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
                elif frame[0] == 1:  # message data: subscription id, log time, payload
                    sub = int.from_bytes(frame[1:5], "little")
                    self.messages[ids[sub]].append((int.from_bytes(frame[5:13], "little"), frame[13:]))
                    if ids[sub] == "/joint_states" and len(self.messages["/joint_states"]) == 10:
                        # long after the state publisher sent it: only the view's copy can come
                        late = [{"id": TOPICS.index(LATE) + 1, "channelId": self.channels[LATE]["id"]}]
                        await ws.send(json.dumps({"op": "subscribe", "subscriptions": late}))


def test_a_live_viewer_sees_the_run_at_its_rate_and_changes_no_bit(tmp_path):
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import JointState

    # ASSUMPTION: 3 s of simulated time outlast the view's discovery (every 0.2 s here) and
    # the client's subscription, however slow the machine (the run waits for neither)
    path = scenario_variant(tmp_path, "step_joint_4", "viewed", duration_s=3.0)
    port = free_port()
    viewer = Viewer(port)
    viewer.start()
    view = [str(executable_path("ddarm_sim", "foxglove_view")), "--ros-args", "-p", f"port:={port}"]
    view += ["-p", "discovery_period_s:=0.2"]
    try:
        result, log, _ = launch_beside(tmp_path, path, "composed", view, "foxglove view ready", "view")
    finally:
        viewer.stop.set()
        viewer.join(10)
    assert result.recorder_coverage.startswith("every tick"), result.recorder_coverage
    assert_same_bits(result.bag, path)  # a viewer connected changes nothing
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


def test_ddarm_launch_view_starts_the_view_beside_the_run_and_says_where(tmp_path):
    """``Launcher(view_port=...)`` (``ddarm launch --view``): the view process runs beside
    the graph, its address printed, and the run's bits are simulate's (what a client gets
    from it: the test above)."""
    import io

    from ddarm_sim.runs.launch import Launcher
    from ddarm_sim.runs.processes import claim_domain
    from ddarm_sim.testing import SAME_BITS

    path = scenario_variant(tmp_path, "step_joint_4", "viewed", duration_s=0.5)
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
    assert (
        f"foxglove view ready: ws://127.0.0.1:{port}" in (tmp_path / "run" / "logs" / "foxglove_view.log").read_text()
    )
    assert_same_bits(result.bag, path)
