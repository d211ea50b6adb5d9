"""A lockstep run under load it must bear (tests/graph_flooder.py beside it): ten extra
subscribers of every per-tick topic, and the user trajectory topic flooded at 1 kHz with
trajectories the trajectory node must refuse. Lockstep makes the load cost time, never
ticks: every tick is recorded and the run's bits are ``ddarm simulate``'s."""

from __future__ import annotations

import re
import sys
from pathlib import Path

import pytest

from ddarm_sim.testing import assert_same_bits, launch_beside, scenario_variant

pytestmark = pytest.mark.ros
FLOODER = Path(__file__).with_name("graph_flooder.py")


@pytest.mark.parametrize("layout", ["composed", "container"])
def test_ten_extra_subscribers_and_a_trajectory_flood_cost_no_tick_and_no_bit(tmp_path, layout):
    path = scenario_variant(tmp_path, "step_joint_4", "flooded", duration_s=1.0)
    result, flooder_log, logs = launch_beside(
        tmp_path, path, layout, [sys.executable, str(FLOODER)], "graph_flooder: 10 x", "flooder"
    )
    # every tick to the last (1 s at 1 kHz: 0..1000): a recorder lagging under the load must
    # still get the last ticks before the graph stops (the plant waits for it)
    assert result.coverage is not None and result.coverage.complete, result.coverage
    assert (result.coverage.first_tick, result.coverage.last_tick) == (0, 1000), result.coverage
    # every extra subscriber was served (how many of its best-effort messages it took is
    # its own process's speed: 8266 of ~100 000 in a loaded CI run)
    m = re.search(r"took (\d+) messages, sent (\d+) trajectories; (\d+) of (\d+) subscriptions took none", flooder_log)
    assert m is not None and int(m.group(1)) > 0 and int(m.group(3)) == 0, flooder_log[-2000:]
    assert "refused trajectory" in logs  # the flood reached the trajectory node, which refused it
    assert_same_bits(result.bag, path)
