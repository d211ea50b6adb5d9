"""The layout shows the architecture: no import cycle between the project's modules,
dependencies one way (nodes -> graph -> cores; ddarm_control never -> ddarm_sim; analysis
never -> runs; the runner never imports a node, nor a node the runner), no crowded folder,
no module over MAX_MODULE_LINES, and each package.xml names what its code imports."""

from __future__ import annotations

import ast
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("ddarm_description", "ddarm_control", "ddarm_sim")
MAX_MODULES_PER_FOLDER = 10
#: a module longer than this holds more than one job: split it by job
MAX_MODULE_LINES = 400


def modules() -> dict[str, Path]:
    out = {}
    for pkg in PACKAGES:
        base = ROOT / pkg
        for f in (base / pkg).rglob("*.py"):
            parts = list(f.relative_to(base).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            out[".".join(parts)] = f
    return out


def _type_checking_blocks(tree: ast.AST) -> set[int]:
    """The ids of the nodes under ``if TYPE_CHECKING:`` (imports for annotations only)."""
    ids = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and getattr(node.test, "id", getattr(node.test, "attr", "")) == "TYPE_CHECKING":
            ids |= {id(n) for stmt in node.body for n in ast.walk(stmt)}
    return ids


def imports_of(path: Path, name: str, known: dict[str, Path]) -> set[str]:
    """The project modules a file imports (anywhere in it, functions included; not the
    annotations-only imports under ``if TYPE_CHECKING:``, which never run)."""
    is_pkg = path.name == "__init__.py"
    found = set()
    tree = ast.parse(path.read_text())
    typing_only = _type_checking_blocks(tree)
    for node in ast.walk(tree):
        if id(node) in typing_only:
            continue
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = name.split(".") if is_pkg else name.split(".")[:-1]
                base = base[: len(base) - node.level + 1]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            targets = [mod] + [f"{mod}.{a.name}" for a in node.names]
        else:
            continue
        for t in targets:
            while t and t not in known:
                t = t.rpartition(".")[0]
            if t and t != name:
                found.add(t)
    return found


def graph() -> dict[str, set[str]]:
    known = modules()
    # a package's __init__ re-exporting its modules is not a dependency of those modules
    return {m: {t for t in imports_of(p, m, known) if not m.startswith(t + ".")} for m, p in known.items()}


def test_no_import_cycle_between_modules():
    g = graph()
    sys.setrecursionlimit(10000)
    index, low, stack, on, cycles = {}, {}, [], set(), []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in g[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                cycles.append(sorted(comp))

    for v in g:
        if v not in index:
            visit(v)
    assert not cycles, f"import cycles: {cycles}"


#: modules outside nodes/ and graph/ that talk ROS themselves (may use graph/)
ROS_ADAPTERS = {
    "ddarm_sim.testing",
    "ddarm_sim.runs.replay",
    "ddarm_sim.runs.launch",
    "ddarm_sim.runs.node_params",
    "ddarm_sim.runs.status_watch",
}


def test_dependencies_point_one_way():
    g = graph()
    bad = []
    for m, deps in g.items():
        for d in deps:
            if m.startswith("ddarm_description") and not d.startswith("ddarm_description"):
                bad.append((m, d))
            if m.startswith("ddarm_control") and d.startswith("ddarm_sim"):
                bad.append((m, d))
            ros = ".nodes" in m or ".graph" in m or m in ROS_ADAPTERS
            if not ros and (".nodes." in d + "." or ".graph." in d + "."):
                bad.append((m, d))  # cores never import the graph or its nodes
            if ".nodes." not in m + "." and ".nodes." in d + ".":
                bad.append((m, d))  # nothing imports a node but a node (the runner starts them)
            if ".nodes." in m + "." and d.startswith("ddarm_sim.runs"):
                bad.append((m, d))  # nodes never import the runner
            if m.startswith("ddarm_sim.analysis") and d.startswith("ddarm_sim.runs"):
                bad.append((m, d))
            if m.startswith("ddarm_sim.plant") and not d.startswith(("ddarm_sim.plant", "ddarm_description")):
                bad.append((m, d))
    assert not bad, f"dependencies against the layering: {bad}"


def test_no_crowded_folder():
    for pkg in PACKAGES:
        for folder in [p for p in (ROOT / pkg / pkg).rglob("*") if p.is_dir() and p.name != "__pycache__"] + [
            ROOT / pkg / pkg
        ]:
            n = len([f for f in folder.glob("*.py") if f.name != "__init__.py"])
            assert n <= MAX_MODULES_PER_FOLDER, f"{folder.relative_to(ROOT)} holds {n} modules"


def test_no_module_over_max_module_lines():
    """Each module of the packages (ddarm_core's Python too) holds one job."""
    files = [*modules().values(), *(ROOT / "ddarm_core" / "ddarm_core").glob("*.py")]
    long = {str(f.relative_to(ROOT)): n for f in files if (n := len(f.read_text().splitlines())) > MAX_MODULE_LINES}
    assert len(files) > 80 and not long, f"over {MAX_MODULE_LINES} lines: {long}"


#: import name -> package.xml key, for the third-party modules the code imports
THIRD_PARTY = {
    "numpy": "python3-numpy",
    "pinocchio": "pinocchio",
    "yaml": "python3-yaml",
    "mcap": "python3-mcap",
    "mcap_ros2": "python3-mcap",
    "zstandard": "python3-zstandard",
    "scipy": "python3-scipy",
    "matplotlib": "python3-matplotlib",
    "ament_index_python": "ament_index_python",
    "rclpy": "rclpy",
    "sensor_msgs": "sensor_msgs",
    "std_msgs": "std_msgs",
    "ddarm_msgs": "ddarm_msgs",
    "trajectory_msgs": "trajectory_msgs",
    "diagnostic_msgs": "diagnostic_msgs",
    "rosgraph_msgs": "rosgraph_msgs",
    "builtin_interfaces": "builtin_interfaces",
    "rcl_interfaces": "rcl_interfaces",
    "control_msgs": "control_msgs",
    "ddarm_description": "ddarm_description",
    "ddarm_control": "ddarm_control",
}


def test_each_package_xml_names_what_its_code_imports():
    for pkg in PACKAGES:
        xml = ET.parse(ROOT / pkg / "package.xml").getroot()
        declared = {e.text for e in xml if e.tag in ("depend", "exec_depend", "build_export_depend")}
        used = set()
        for f in (ROOT / pkg / pkg).rglob("*.py"):
            for node in ast.walk(ast.parse(f.read_text())):
                names = (
                    [a.name for a in node.names]
                    if isinstance(node, ast.Import)
                    else [node.module]
                    if isinstance(node, ast.ImportFrom) and not node.level
                    else []
                )
                used |= {n.split(".")[0] for n in names if n}
        needed = {THIRD_PARTY[m] for m in used if m in THIRD_PARTY and m != pkg}
        assert needed <= declared, f"{pkg}/package.xml lacks {sorted(needed - declared)}"
