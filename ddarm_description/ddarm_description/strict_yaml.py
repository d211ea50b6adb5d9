"""Strict loading of YAML into frozen dataclasses, the same for a ROS 2 node's parameter
values (``to_parameters``, ``from_parameters``), and the ASSUMPTION comments of a file.

An unknown key, a missing key or a value of the wrong type is a ``ConfigError``
naming the file and the dotted key path. YAML is read with a ``yaml.SafeLoader`` (so a
file can never construct Python objects) that also reads YAML 1.2's floats (``1e9``).
"""

from __future__ import annotations

import dataclasses
import enum
import math
import re
import types
import typing
from collections.abc import Collection, Mapping
from pathlib import Path
from typing import Any, TypeVar

import yaml

from .errors import ConfigError

T = TypeVar("T")


class _Loader(yaml.SafeLoader):
    """yaml's SafeLoader with YAML 1.2's floats: PyYAML follows YAML 1.1, where ``1.0e9``
    and ``1e9`` (no sign in the exponent) are strings; a user writing a duration that way
    means a number."""


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9][0-9_]*)[eE][-+]?[0-9]+$"),
    list("-+0123456789."),
)


def read_yaml(path: Path | str) -> Any:
    """Parse a YAML file safely; a syntax error becomes a ConfigError naming the file."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise ConfigError(str(path), "<file>", f"cannot read: {exc}") from exc
    try:
        return yaml.load(text, Loader=_Loader)  # noqa: S506 (a SafeLoader subclass)
    except yaml.YAMLError as exc:
        raise ConfigError(str(path), "<file>", f"malformed YAML: {exc}") from exc


def load_dataclass(cls: type[T], data: Any, source: str, key: str = "") -> T:
    """Build ``cls`` from ``data`` (parsed YAML), checking keys and types recursively."""
    return _convert(cls, data, source, key or cls.__name__)


def _convert(tp: Any, value: Any, source: str, key: str) -> Any:
    origin = typing.get_origin(tp)
    args = typing.get_args(tp)
    if dataclasses.is_dataclass(tp):
        return _convert_dataclass(tp, value, source, key)
    if origin in (typing.Union, types.UnionType):
        if value is None and type(None) in args:
            return None
        errors = []
        for arg in args:
            if arg is type(None):
                continue
            try:
                return _convert(arg, value, source, key)
            except ConfigError as exc:  # said with the inner key it is about (".seed: missing key")
                inner = exc.key.removeprefix(key)
                errors.append(f"{inner.lstrip('.')}: {exc.reason}" if inner else exc.reason)
        raise ConfigError(source, key, "; ".join(errors))
    if origin is typing.Literal:
        if value not in args:
            raise ConfigError(source, key, f"must be one of {list(args)}, got {value!r}")
        return value
    if origin is tuple:
        if not isinstance(value, (list, tuple)):
            raise ConfigError(source, key, f"expected a list, got {type(value).__name__}")
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_convert(args[0], v, source, f"{key}[{i}]") for i, v in enumerate(value))
        if len(args) != len(value):
            raise ConfigError(source, key, f"expected {len(args)} items, got {len(value)}")
        return tuple(_convert(a, v, source, f"{key}[{i}]") for i, (a, v) in enumerate(zip(args, value)))
    if origin is dict:
        if not isinstance(value, dict):
            raise ConfigError(source, key, f"expected a mapping, got {type(value).__name__}")
        return {str(k): _convert(args[1], v, source, f"{key}.{k}") for k, v in value.items()}
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(source, key, f"expected a number, got {value!r}")
        if not math.isfinite(float(value)):
            raise ConfigError(source, key, f"must be finite, got {value!r}")
        return float(value)
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(source, key, f"expected an integer, got {value!r}")
        return value
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(source, key, f"expected true or false, got {value!r}")
        return value
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError(source, key, f"expected a string, got {value!r}")
        return value
    if isinstance(tp, type) and issubclass(tp, enum.Enum):
        try:
            return tp(value)
        except ValueError:
            raise ConfigError(source, key, f"must be one of {[m.value for m in tp]}, got {value!r}") from None
    if tp is Any:
        return value
    raise TypeError(f"strict_yaml cannot convert to {tp!r} at {key}")


def _convert_dataclass(cls: Any, value: Any, source: str, key: str) -> Any:
    if not isinstance(value, dict):
        raise ConfigError(source, key, f"expected a mapping, got {type(value).__name__}")
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    unknown = sorted(set(map(str, value)) - set(fields))
    if unknown:
        raise ConfigError(source, f"{key}.{unknown[0]}", f"unknown key (allowed: {', '.join(sorted(fields))})")
    kwargs = {}
    for name, field in fields.items():
        sub = f"{key}.{name}"
        if name in value:
            kwargs[name] = _convert(hints[name], value[name], source, sub)
        elif field.default is dataclasses.MISSING and field.default_factory is dataclasses.MISSING:
            raise ConfigError(source, sub, "missing key")
    try:
        return cls(**kwargs)
    except ConfigError:
        raise
    except (ValueError, TypeError) as exc:
        raise ConfigError(source, key, str(exc)) from exc


def parameter_doc(description: str, unit: str = "", low: float | None = None, high: float | None = None) -> dict:
    """A dataclass field's metadata for the node parameter it becomes: its words, unit and
    bounds (ddarm_control's ``field_parameters`` declares the parameter from them)."""
    return {"description": description, "unit": unit, "low": low, "high": high}


def to_parameters(obj: Any, skip: Collection[str] = (), prefix: str = "") -> dict[str, Any]:
    """A dataclass's fields as a ROS 2 node's parameter values: a nested dataclass's
    fields under dotted names (``outer.inner``, as a parameters file's nested keys
    become), tuples as lists, an enum by its value; None (not set) left out, so the
    node's declared default stands. ``skip``: fields the node takes otherwise."""
    out: dict[str, Any] = {}
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        if f.name in skip or value is None:
            continue
        name = prefix + f.name
        if dataclasses.is_dataclass(value):
            out.update(to_parameters(value, prefix=f"{name}."))
        elif isinstance(value, (tuple, list)):
            out[name] = [v.value if isinstance(v, enum.Enum) else v for v in value]
        else:
            out[name] = value.value if isinstance(value, enum.Enum) else value
    return out


def from_parameters(cls: type[T], values: Mapping[str, Any], source: str, **given: Any) -> T:
    """``cls`` from a node's parameter values (``to_parameters``' inverse), strictly as
    from YAML: dotted names nested, rclpy's arrays as lists, a value that is not set
    (None) left to the field's default; ``given``: the fields the node takes otherwise."""
    nested: dict[str, Any] = {}
    for name, value in values.items():
        if value is None:
            continue
        *outer, last = name.split(".")
        level = nested
        for part in outer:
            level = level.setdefault(part, {})
        level[last] = list(value) if not isinstance(value, (str, bytes)) and hasattr(value, "__len__") else value
    return load_dataclass(cls, {**nested, **given}, source)


def assumptions(path: Path | str) -> list[tuple[str, str]]:
    """Every ASSUMPTION of a data file, as (key path, its comment text): the comment
    block (or inline comment) that says ASSUMPTION and the key it stands on or above
    (a block at the end of a section: the key above it)."""
    lines = Path(path).read_text().splitlines()
    out: list[tuple[str, str]] = []
    stack: list[tuple[int, str]] = []  # (indent, key) of the enclosing keys
    block: list[str] = []
    for line in [*lines, "end:"]:
        text = line.strip()
        indent = len(line) - len(line.lstrip())
        if text.startswith("#"):
            block.append(text.lstrip("# "))
            continue
        if not text:
            continue
        body = text[2:] if text.startswith("- ") else text
        key, _, value = body.partition(":")
        if text.startswith("- ") and key == "name":
            key = value.split("#")[0].strip()  # a list item: its name
        inline = line.split(" # ", 1)[1].strip() if " # " in line else ""
        pending = " ".join(" ".join(block).split())
        if "ASSUMPTION" in pending and stack and (indent == 0 or indent < stack[-1][0]):
            out.append((".".join(k for _, k in stack), pending))  # closes the section above
            pending = ""
        while stack and stack[-1][0] >= indent:
            stack.pop()
        stack.append((indent, key.strip()))
        words = " ".join(w for w in (pending, inline) if w)
        if "ASSUMPTION" in words and indent > 0:
            out.append((".".join(k for _, k in stack), words))
        block = []
    return out
