"""A dataclass as a ROS 2 node's parameter values and back (strict_yaml.to_parameters,
from_parameters): nested dataclasses, tuples, enums, Literals and unset values, strict as
the YAML loader, checked against values written out by hand."""

from __future__ import annotations

import array
import enum
from dataclasses import dataclass, field
from typing import Literal

import pytest

from ddarm_description.errors import ConfigError
from ddarm_description.strict_yaml import from_parameters, to_parameters


class Wiring(enum.Enum):
    DIRECT = "direct"
    GEARED = "geared"


@dataclass(frozen=True)
class Gains:
    kp: float = 1.0
    kv: float | None = None


@dataclass(frozen=True)
class Joint:
    name: str
    gains: Gains = field(default_factory=Gains)
    wiring: Wiring = Wiring.DIRECT
    scheme: Literal["rk4", "euler"] = "rk4"
    limits: tuple[float, ...] | None = None
    locked: tuple[str, ...] = ()
    seed: int | None = None
    on: bool = True


def test_nested_fields_become_dotted_names_and_unset_ones_are_left_out():
    j = Joint("joint_2", Gains(2.5, 0.25), Wiring.GEARED, "euler", (1.0, -1.0), ("joint_1",), 7, False)
    assert to_parameters(j) == {
        "name": "joint_2",
        "gains.kp": 2.5,
        "gains.kv": 0.25,
        "wiring": "geared",
        "scheme": "euler",
        "limits": [1.0, -1.0],
        "locked": ["joint_1"],
        "seed": 7,
        "on": False,
    }
    assert to_parameters(Joint("joint_1")) == {
        "name": "joint_1",
        "gains.kp": 1.0,
        "wiring": "direct",
        "scheme": "rk4",
        "locked": [],
        "on": True,
    }
    assert "name" not in to_parameters(Joint("joint_1"), skip=("name",))


def test_parameter_values_as_rclpy_gives_them_build_the_same_dataclass():
    j = Joint("joint_2", Gains(2.5, 0.25), Wiring.GEARED, "euler", (1.0, -1.0), ("joint_1",), 7, False)
    assert from_parameters(Joint, to_parameters(j), "test") == j
    # rclpy: a double array as array('d'), an unset parameter as None
    values = {"name": "joint_3", "gains.kp": 4.0, "gains.kv": None, "limits": array.array("d", [0.5]), "seed": None}
    assert from_parameters(Joint, values, "test") == Joint("joint_3", Gains(4.0), limits=(0.5,))
    assert from_parameters(Joint, {}, "test", name="given") == Joint("given")


@pytest.mark.parametrize(
    "values,key,reason",
    [
        ({"name": "j", "gains.kq": 1.0}, "Joint.gains.kq", "unknown key"),
        ({"name": "j", "wiring": "belt"}, "Joint.wiring", "must be one of ['direct', 'geared']"),
        ({"name": "j", "scheme": "rk5"}, "Joint.scheme", "must be one of ['rk4', 'euler']"),
        ({"name": "j", "gains.kp": "high"}, "Joint.gains.kp", "expected a number"),
        ({"name": "j", "seed": 1.5}, "Joint.seed", "expected an integer"),
        ({"gains.kp": 1.0}, "Joint.name", "missing key"),
    ],
)
def test_a_bad_or_unknown_value_is_a_config_error_naming_its_parameter(values, key, reason):
    with pytest.raises(ConfigError) as err:
        from_parameters(Joint, values, "node parameters")
    assert err.value.key == key and reason in err.value.reason, err.value
