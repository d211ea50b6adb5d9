"""Every live parameter (not read-only) of every node, set while it runs to random values
of every type: applied when the parameter's declaration allows the value (its type, finite,
within its bounds), refused with a reason otherwise, and the node goes on answering (its
value the last one applied). Random values from hypothesis (profile "ci": a fixed seed)."""

from __future__ import annotations

import math

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from rcl_interfaces.srv import GetParameters, SetParameters
from rclpy.parameter import Parameter, parameter_value_to_python

from ddarm_control.graph import node_parameters as control
from ddarm_sim.graph import node_parameters as sim

pytestmark = [pytest.mark.ros, pytest.mark.fuzz]

#: node -> (package, executable, start-up parameters, its table)
NODES = {
    "plant": ("ddarm_sim", "plant", {"duration_s": 0.0}, sim.PLANT_PARAMETERS),
    "trajectory": ("ddarm_control", "trajectory", None, control.TRAJECTORY_PARAMETERS),
    "servo": ("ddarm_control", "servo", None, control.SERVO_PARAMETERS),
}
LIVE = [(node, p) for node, (_, _, _, table) in NODES.items() for p in table if not p.read_only]
VALUES = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(min_value=-(2**62), max_value=2**62),
    st.booleans(),
    st.text(max_size=8),
    st.lists(st.floats(allow_nan=False), max_size=3),
)


def allowed(p, value) -> bool:
    """What the declaration allows, written out: a bool a bool, a double a finite float
    (rclpy refuses an integer for a double), an integer an int; within [low, high]."""
    if isinstance(p.default, bool):  # a switch takes a bool, nothing else
        return isinstance(value, bool)
    is_float = isinstance(p.default, float)
    if isinstance(value, bool) or not isinstance(value, float if is_float else int):
        return False
    return math.isfinite(value) and p.low <= value <= p.high


@pytest.fixture(scope="module")
def running(tmp_path_factory):
    from ddarm_sim.testing import RosDomain

    domain = RosDomain(tmp_path_factory.mktemp("live"))
    procs = {}
    for node, (package, exe, params, _) in NODES.items():
        procs[node] = domain.start(package, exe, params=params)
        assert procs[node].wait_for_output("ready", timeout=120), procs[node].log()
    clients = {
        node: (
            domain.probe.node.create_client(SetParameters, f"/{node}/set_parameters"),
            domain.probe.node.create_client(GetParameters, f"/{node}/get_parameters"),
        )
        for node in NODES
    }
    for set_client, get_client in clients.values():
        assert domain.probe.spin_until(lambda: set_client.service_is_ready() and get_client.service_is_ready(), 60)
    yield domain, procs, clients
    domain.close()


def call(domain, client, request):
    future = client.call_async(request)
    assert domain.probe.spin_until(lambda: future.done(), 30)
    return future.result()


@pytest.mark.parametrize("node,param", LIVE, ids=[f"{n}.{p.name}" for n, p in LIVE])
@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(value=VALUES)
def test_a_live_parameter_takes_what_its_declaration_allows_and_refuses_the_rest(running, node, param, value):
    domain, procs, clients = running
    set_client, get_client = clients[node]

    def value_now():
        got = call(domain, get_client, GetParameters.Request(names=[param.name]))
        return parameter_value_to_python(got.values[0])

    before = value_now()
    update = Parameter(param.name, value=value).to_parameter_msg()
    result = call(domain, set_client, SetParameters.Request(parameters=[update])).results[0]
    if allowed(param, value):
        assert result.successful, (value, result.reason)
        assert value_now() == value
    else:
        assert not result.successful and result.reason, value
        assert value_now() == before
    assert procs[node].alive(), procs[node].log()[-2000:]
