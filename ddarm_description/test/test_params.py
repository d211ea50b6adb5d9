"""The data file loads strictly and satisfies eq. (9)'s identities (Table 3)."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
import yaml

from ddarm_description.errors import ConfigError, InvariantError
from ddarm_description.params import load_arm_params
from ddarm_description.paths import arm_data_path


@pytest.fixture
def raw() -> dict:
    return yaml.safe_load(arm_data_path().read_text())


def _write(tmp_path: Path, data: dict) -> Path:
    path = tmp_path / "arm.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def test_identities_hold_for_every_joint():
    params = load_arm_params()
    for joint in params.joints:
        act = joint.actuator
        # eq. (9): K* = sum Ka Kt / R, C = sum Kt^2 / R; Table 3 printed columns
        assert math.isclose(act.kstar_nm_per_v, act.printed_kstar_nm_per_v, rel_tol=0.005)
        assert math.isclose(act.c_nms_per_rad, act.printed_c_nms_per_rad, rel_tol=0.005)
    assert params.kstar[1] == pytest.approx(15.83, abs=0.005)  # two motors summed
    assert params.back_emf_damping[3] == pytest.approx(2.31, abs=0.006)


def test_derived_figures():
    params = load_arm_params()
    assert params.encoder_step[0] == 2 * math.pi / 2**16
    assert params.encoder_step[5] == 2 * math.pi / 2**15
    assert math.degrees(params.velocity_quantum[0]) == pytest.approx(2.0)
    assert math.degrees(params.velocity_quantum[5]) == pytest.approx(4.0)
    assert math.degrees(params.upper[0] - params.lower[0]) == pytest.approx(330.0)
    assert math.degrees(params.upper[1] - params.lower[1]) == pytest.approx(180.0)


def test_misread_ocr_cell_is_refused_naming_the_key(raw, tmp_path):
    raw["joints"][0]["actuator"]["motors"][0]["kt_nm_per_a"] = 0.26  # the OCR's reading
    with pytest.raises(InvariantError) as err:
        load_arm_params(_write(tmp_path, raw))
    assert "joints[0].actuator.printed_kstar_nm_per_v" in str(err.value)
    assert "joint_1" in str(err.value)


def test_unknown_key_is_refused_naming_it(raw, tmp_path):
    raw["joints"][2]["link"]["mas_kg"] = 1.0
    with pytest.raises(ConfigError, match=r"joints\[2\]\.link\.mas_kg: unknown key"):
        load_arm_params(_write(tmp_path, raw))


def test_missing_key_is_refused_naming_it(raw, tmp_path):
    del raw["joints"][4]["encoder_bits"]
    with pytest.raises(ConfigError, match=r"joints\[4\]\.encoder_bits: missing key"):
        load_arm_params(_write(tmp_path, raw))


def test_wrong_type_is_refused(raw, tmp_path):
    raw["gravity_m_s2"] = "strong"
    with pytest.raises(ConfigError, match="gravity_m_s2: expected a number"):
        load_arm_params(_write(tmp_path, raw))


def test_unsafe_yaml_is_refused(tmp_path):
    path = tmp_path / "arm.yaml"
    path.write_text("gravity_m_s2: !!python/object/apply:os.system ['true']\n")
    with pytest.raises(ConfigError, match="malformed YAML"):
        load_arm_params(path)


def test_loaded_data_is_frozen():
    params = load_arm_params()
    with pytest.raises(AttributeError):
        params.gravity_m_s2 = 1.0
    with pytest.raises(ValueError):
        params.kstar[0] = 0.0


def test_every_assumption_of_the_data_file_is_listed_with_its_key():
    """Each line that says ASSUMPTION (but the header's rule) is in exactly one listed
    entry, under a key of the file; the report's list cannot miss one."""
    from ddarm_description.paths import arm_data_path
    from ddarm_description.strict_yaml import assumptions

    listed = assumptions(arm_data_path())
    marked = [
        line.split("#", 1)[1].lstrip("# ").strip()
        for line in arm_data_path().read_text().splitlines()
        if "ASSUMPTION" in line and "Every ASSUMPTION" not in line
    ]
    assert len(marked) >= 15
    for text in marked:
        assert sum(" ".join(text.split()) in entry for _, entry in listed) == 1, text
    keys = {k for k, _ in listed}
    assert {
        "stiffness.load_fraction_of_peak_torque",
        "repeatability.feedforward_components",
        "servo.brake_knee_fraction_of_speed_limit",
        "joints.joint_3.actuator.peak_torque_nm",
    } <= keys
