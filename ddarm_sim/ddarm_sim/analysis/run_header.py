"""What a run was, for the head of its report: how it ran (``run.yaml``, which ``ddarm
launch`` writes into the run directory), what drove each joint and with which gains,
the noise seed, and the user trajectories the graph accepted (from the bag's record of
the trajectory node's status).
"""

from __future__ import annotations

import dataclasses
import re
from dataclasses import dataclass
from pathlib import Path

import yaml

#: the run directory's record of how the run ran (``RunFacts``)
RUN_FILE = "run.yaml"


@dataclass(frozen=True)
class RunFacts:
    """How a launched run ran, beside what its scenario says."""

    scenario: str
    layout: str
    external_joints: tuple[str, ...] = ()
    realtime: bool = False
    interrupted: bool = False  # stopped by a signal (Ctrl-C) before the scenario's end
    exit_code: int = 0

    def write(self, run_dir: Path) -> Path:
        path = Path(run_dir) / RUN_FILE
        facts = dataclasses.asdict(self)
        facts["external_joints"] = list(self.external_joints)
        path.write_text(yaml.safe_dump(facts, sort_keys=False))
        return path

    @classmethod
    def read(cls, run_dir: Path) -> RunFacts | None:
        """The run directory's facts, None where it has none (a bag recorded otherwise)."""
        path = Path(run_dir) / RUN_FILE
        if not path.is_file():
            return None
        data = yaml.safe_load(path.read_text()) or {}
        known = {f.name for f in dataclasses.fields(cls)}
        data = {k: v for k, v in data.items() if k in known}
        data["external_joints"] = tuple(data.get("external_joints") or ())
        return cls(**data)


#: the trajectory node's word for a trajectory it took (nodes/trajectory_node.py)
ACCEPTED = re.compile(r"accepted trajectory of (\d+) points from tick (\d+) as reference (\d+)")


def accepted_trajectories(bag_file) -> list[str]:
    """The trajectory node's statuses recorded in the bag that accepted a trajectory."""
    topic = "/ddarm/trajectory/status"
    if topic not in bag_file.topics():
        return []
    return [s.message for _, _, msg in bag_file.decoded({topic}) for s in msg.status if ACCEPTED.search(s.message)]


def header_lines(scenario, facts: RunFacts | None, accepted: list[str], ran: str) -> list[str]:
    """The report's first section: how the run ran (``ran``: "ddarm simulate", ...)."""
    lines = ["## The run", ""]
    if facts is not None:
        lines.append(
            f"- {ran}: layout {facts.layout}"
            + (", on the wall clock (realtime)" if facts.realtime else ", lockstep")
            + ("; **interrupted** before the scenario's end" if facts.interrupted else "")
            + (f"; exit status {facts.exit_code}" if facts.exit_code else "")
        )
        if facts.external_joints:
            lines.append(f"- external joints (your controller): {', '.join(facts.external_joints)}")
    else:
        lines.append(f"- {ran}")
    if scenario is not None:
        lines += [f"- {line}" for line in controller_lines(scenario, facts.external_joints if facts else ())]
        seed = scenario.plant.seed
        lines.append(f"- noise seed: {seed}" if seed is not None else "- noise: none")
    if accepted:
        lines.append("- user trajectories: " + "; ".join(accepted))
    return [*lines, ""]


def controller_lines(scenario, external: tuple[str, ...]) -> list[str]:
    """What drives each joint: the paper's servo with its gains, or a controller class."""
    from ddarm_control.controller import servo_config
    from ddarm_description.indirect_drive import select_arm
    from ddarm_description.params import load_arm_params

    arm = select_arm(scenario.arm, load_arm_params())
    out = []
    for c in scenario.controllers:
        options = ", ".join(f"{k} {v:g}" for k, v in c.options.items())
        out.append(f"{', '.join(c.joints)}: {c.class_path}" + (f" ({options})" if options else ""))
    servos = []
    for joint in scenario.servo_joints:
        if joint in external:
            continue
        cfg = servo_config(arm, scenario.controller_spec(), joint, scenario.q_design, scenario.feedforward.payload_kg)
        servos.append(f"{joint} Kp {cfg.kp:.4g} V/rad, Kv {cfg.kv:.4g} V s/rad")
    if servos:
        out.append(f"the paper's servo (damping factor {scenario.controller.damping_factor:g}): " + "; ".join(servos))
    return out
