"""A node's parameters: each declared with its type, unit, description and bounds
(``Param``), checked at start (a bad one is a ``StartupError``: one line, exit 2) and on
every update (refused with a reason, the node going on)."""

from __future__ import annotations

import dataclasses
import enum
import math
import types
import typing
from collections.abc import Callable, Collection, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, TypeVar

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy.exceptions import ParameterException
from rclpy.node import Node
from rclpy.parameter import Parameter

from ddarm_description.errors import ConfigError
from ddarm_description.strict_yaml import from_parameters

T = TypeVar("T")

# -- parameters -----------------------------------------------------------------------
#: the types a parameter without a default value (``Param.default`` None or ``[]``) is
#: declared with: rclpy then knows its type although no value is set
OPTIONAL_TYPES = {
    "double": Parameter.Type.DOUBLE,
    "integer": Parameter.Type.INTEGER,
    "string": Parameter.Type.STRING,
    "double_array": Parameter.Type.DOUBLE_ARRAY,
    "string_array": Parameter.Type.STRING_ARRAY,
}


@dataclass(frozen=True)
class Param:
    """One declared parameter: name, default, unit, description and bounds.

    ``default`` None (a number that may be left unset, e.g. a gain that is designed
    unless given) or ``[]`` (a list of names that may be empty) needs ``type``, one of
    OPTIONAL_TYPES: the parameter is declared with that type and no value (rclpy's
    uninitialised parameter), and the node reads None or ``[]`` when it is not set. No
    sentinel values (-1, ``[""]``, comma-separated strings)."""

    name: str
    default: Any
    description: str
    unit: str = ""
    low: float | None = None
    high: float | None = None
    choices: Sequence[str] = ()
    read_only: bool = False
    type: str = ""

    def __post_init__(self) -> None:
        if (self.default is None or self.default == []) and self.type not in OPTIONAL_TYPES:
            raise ValueError(f"parameter {self.name}: no default value needs a type (one of {sorted(OPTIONAL_TYPES)})")
        if (self.low is None) != (self.high is None):
            raise ValueError(f"parameter {self.name}: bounds come in pairs, got low {self.low}, high {self.high}")

    @property
    def optional(self) -> bool:
        return self.default is None or self.default == []

    @property
    def is_number(self) -> bool:
        if self.type in ("double", "integer"):
            return True
        return isinstance(self.default, (int, float)) and not isinstance(self.default, bool)


def field_parameters(
    cls: type,
    *,
    skip: Collection[str] = (),
    choices: Mapping[str, Sequence[str]] | None = None,
    read_only: bool = True,
    prefix: str = "",
) -> list[Param]:
    """The parameters a node declares for the fields of the dataclass ``cls``, named as
    ``strict_yaml.to_parameters`` writes them (a nested dataclass's fields dotted): type
    and default from the field's, description, unit and bounds from its metadata
    (``description``, ``unit``, ``low``, ``high``), choices from a Literal or an enum (or
    ``choices``, by name). ``skip``: fields the node takes otherwise."""
    hints = typing.get_type_hints(cls)
    out: list[Param] = []
    for f in dataclasses.fields(cls):
        name, tp = prefix + f.name, hints[f.name]
        if f.name in skip:
            continue
        if dataclasses.is_dataclass(tp):
            out += field_parameters(tp, choices=choices, read_only=read_only, prefix=f"{name}.")  # type: ignore[arg-type]
            continue
        if "description" not in f.metadata:
            raise ValueError(f"{cls.__name__}.{f.name}: a parameter needs a description in the field's metadata")
        args = typing.get_args(tp)
        optional = typing.get_origin(tp) in (typing.Union, types.UnionType) and type(None) in args
        base = next(a for a in args if a is not type(None)) if optional else tp
        kind, allowed = _kind(base, name)
        default = f.default_factory() if f.default_factory is not dataclasses.MISSING else f.default
        if default is dataclasses.MISSING:
            raise ValueError(f"{cls.__name__}.{f.name}: a parameter needs a default")
        value = (
            [*default] if isinstance(default, tuple) else default.value if isinstance(default, enum.Enum) else default
        )
        meta = f.metadata
        out.append(
            Param(
                name,
                value,
                meta["description"],
                meta.get("unit") or "",
                meta.get("low"),
                meta.get("high"),
                choices=tuple((choices or {}).get(name, allowed)),
                read_only=read_only,
                type=kind if value is None or value == [] else "",
            )
        )
    return out


def config_from(cls: type[T], values: Mapping[str, Any], **given: Any) -> T:
    """The dataclass ``cls`` from a node's parameter values (those of its fields, as
    ``field_parameters`` declares them; ``given``: the fields the node takes otherwise);
    a bad one is a ``StartupError`` naming it."""
    names = [f.name for f in dataclasses.fields(cls)]  # type: ignore[arg-type]
    try:
        mine = {k: v for k, v in values.items() if k.split(".")[0] in names}
        return from_parameters(cls, mine, "parameters", **given)
    except ConfigError as exc:  # of one parameter, or of the class's own checks ("<field> needs ...")
        name = exc.key.removeprefix(cls.__name__).lstrip(".")
        name = name or next((n for n in names if exc.reason.startswith(f"{n} ")), "")
        raise StartupError(f"parameter {name}: {exc.reason}" if name else f"parameters: {exc.reason}") from None


def _kind(tp: Any, name: str) -> tuple[str, tuple[str, ...]]:
    """The ROS 2 parameter type of a field's type (OPTIONAL_TYPES' names), and its choices."""
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if origin is typing.Literal:
        return "string", tuple(map(str, args))
    if isinstance(tp, type) and issubclass(tp, enum.Enum):
        return "string", tuple(str(m.value) for m in tp)
    if origin is tuple and args and args[0] in (float, str):
        return ("double_array" if args[0] is float else "string_array"), ()
    scalar = {float: "double", int: "integer", str: "string", bool: "bool"}.get(tp)
    if scalar is None:
        raise TypeError(f"parameter {name}: no ROS 2 parameter type for {tp!r}")
    return scalar, ()


class StartupError(ValueError):
    """A node cannot start with the parameters it was given: ``run_node`` prints the
    reason on one line and exits 2 (no traceback), as a CLI does for a bad option."""


def declare_parameters(
    node: Node, params: Sequence[Param], on_update: Callable[[str, Any], None] | None = None
) -> dict[str, Any]:
    """Declare with type, unit, description and bounds; refuse bad updates with a reason.

    Returns the values as a live dict: an accepted update of a parameter that is not
    read-only is written into it (and handed to ``on_update``), so a node that reads its
    parameters from the dict sees every accepted update.
    """
    table = {p.name: p for p in params}
    for p in params:
        text = f"{p.description} [{p.unit}]" if p.unit else p.description
        desc = ParameterDescriptor(description=text, read_only=p.read_only)
        if p.choices:
            desc.additional_constraints = "one of: " + ", ".join(p.choices)
        if p.low is None or p.high is None:
            pass
        elif isinstance(p.default, float) or p.type == "double":
            desc.floating_point_range = [FloatingPointRange(from_value=float(p.low), to_value=float(p.high), step=0.0)]
        elif p.is_number:
            desc.integer_range = [IntegerRange(from_value=int(p.low), to_value=int(p.high), step=1)]
        try:
            node.declare_parameter(p.name, OPTIONAL_TYPES[p.type] if p.optional else p.default, desc)
        except ParameterException as exc:  # an override of the wrong type or out of range
            raise StartupError(f"parameter {p.name}: {exc}") from None

    def check(updates) -> SetParametersResult:
        for update in updates:
            spec = table.get(update.name)
            if spec is None:
                continue
            reason = _parameter_problem(spec, update.value)
            if reason:
                return SetParametersResult(successful=False, reason=f"{update.name}: {reason}")
        for update in updates:
            if update.name in table and not table[update.name].read_only:
                values[update.name] = update.value
                if on_update is not None:
                    on_update(update.name, update.value)
        return SetParametersResult(successful=True)

    values = {p.name: _value(node, p) for p in params}
    node.add_on_set_parameters_callback(check)
    for p in params:
        if p.optional and values[p.name] in (None, []):
            continue
        reason = _parameter_problem(p, values[p.name])
        if reason:
            raise StartupError(f"parameter {p.name}: {reason}")
    return values


def _value(node: Node, p: Param) -> Any:
    """The parameter's value; an optional one that is not set: None, or [] for a list."""
    value = node.get_parameter(p.name).value if not p.optional else node.get_parameter_or(p.name).value
    if value is None and p.default == []:
        return []
    return list(value) if p.type == "string_array" and value is not None else value


def _parameter_problem(spec: Param, value: Any) -> str:
    if isinstance(spec.default, bool):
        return "" if isinstance(value, bool) else f"expected a bool, got {value!r}"
    if spec.type == "string_array":
        ok = isinstance(value, (list, tuple)) and all(isinstance(v, str) and v for v in value)
        if not ok:
            return f"expected a list of names, got {value!r}"
        unknown = [v for v in value if spec.choices and v not in spec.choices]
        return f"{unknown} not among {list(spec.choices)}" if unknown else ""
    if spec.type == "double_array":
        ok = isinstance(value, Sequence) and all(
            isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in value
        )
        return "" if ok else f"expected a list of finite numbers, got {value!r}"
    if spec.type == "string" and spec.choices and value not in spec.choices:
        return f"{value!r} is not one of {list(spec.choices)}"
    if spec.is_number:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            return f"expected a number, got {value!r}"
        if not math.isfinite(value):
            return f"must be finite, got {value!r}"
        if spec.low is not None and spec.high is not None and not spec.low <= value <= spec.high:
            return f"{value} outside [{spec.low}, {spec.high}] {spec.unit}".rstrip()
    if isinstance(spec.default, str) and spec.choices and value not in spec.choices:
        return f"{value!r} is not one of {list(spec.choices)}"
    if isinstance(spec.default, (list, tuple)) and not isinstance(value, (list, tuple)):
        return f"expected a list, got {value!r}"
    if isinstance(spec.default, (list, tuple)) and value and isinstance(spec.default[0], float):
        bad = [v for v in value if not (isinstance(v, (int, float)) and math.isfinite(v))]
        if bad:
            return f"values must be finite numbers, got {bad}"
    return ""
