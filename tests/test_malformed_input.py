"""Malformed input on every topic the graph's nodes subscribe to, during a launched,
recorded run (tests/graph_fuzzer.py beside it: random byte strings published serialized,
and commands stamped at no tick of the run): no node dies, the recorder keeps every tick
and its bag stays complete and readable, and the run's bits are ``ddarm simulate``'s, as
without the fuzzer (none of its messages is valid, so none may change a tick)."""

from __future__ import annotations

import contextlib
import sys
from pathlib import Path

import pytest

from ddarm_sim.recording.bag import MalformedMessagesWarning, info
from ddarm_sim.testing import assert_same_bits, launch_beside, scenario_variant

pytestmark = pytest.mark.ros
FUZZER = Path(__file__).with_name("graph_fuzzer.py")
TOPICS = [
    "/ddarm/joint_4/command",
    "/joint_states",
    "/clock",
    "/ddarm/recorder/progress",
    "/ddarm/joint_trajectory",
    "/ddarm/disturbance",
    "/ddarm/reference",
    "/ddarm/feedforward",
]


@pytest.mark.parametrize("layout", ["composed", "container"])
def test_malformed_messages_on_every_input_change_nothing_and_kill_nothing(tmp_path, layout):
    path = scenario_variant(tmp_path, "step_joint_4", "fuzzed", duration_s=1.5)
    result, _, logs = launch_beside(
        tmp_path,
        path,
        layout,
        [sys.executable, str(FUZZER), "--seconds", "600", "--topics", *TOPICS],
        "graph_fuzzer: publishing",
        "fuzzer",
    )
    assert result.coverage is not None and result.coverage.complete, result.coverage
    if layout == "composed":  # (a container's recorder takes the graph's topics in-process)
        assert "(stamp, #" in logs  # the recorder said what it could not trust
        assert "bytes that are no JointCommand" in logs  # the plant read them and refused them
        # a progress for a tick not yet published is no recorder's: the flow control holds
        assert "refused progress" in logs
    summary = info(result.bag)  # the bag closed, with its summary
    assert summary.topics["/joint_states"][1] >= 1501
    with pytest.warns(MalformedMessagesWarning) if layout == "composed" else contextlib.nullcontext():
        assert_same_bits(result.bag, path)  # the fuzzer's bytes skipped, said once
