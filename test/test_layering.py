"""The layering the design promises: the math and the bag tools never need a ROS runtime."""

import ast
import subprocess
import sys
from pathlib import Path

PKG = Path(__file__).resolve().parents[1] / "arnnedvsc_ros"
NO_ROS = ["core", "bag", "analysis", "sweep", "tune", "identify", "params", "factory.py",
          "offline.py", "warmup.py", "plots.py", "limits.py", "safe_json.py"]


def _imports(path: Path) -> set[str]:
    names: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names.update(a.name.split(".")[0] for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module:
            names.add(node.module.split(".")[0])
    return names


def test_no_ros_import_below_the_pure_layers():
    files = [f for part in NO_ROS for f in ((PKG / part).rglob("*.py") if (PKG / part).is_dir()
                                             else [PKG / part])]
    assert len(files) > 20
    ros = {"rclpy", "launch", "launch_ros", "rosbag2_py", "tf2_ros", "std_msgs", "sensor_msgs"}
    offenders = {str(f.relative_to(PKG)): sorted(_imports(f) & ros) for f in files
                 if _imports(f) & ros}
    assert not offenders


def test_offline_commands_run_with_rclpy_unimportable(tmp_path):
    """`arnnedvsc sim` must work where rclpy is missing: block it and run a short sim."""
    code = (
        "import sys; sys.modules['rclpy'] = None\n"
        "from arnnedvsc_ros.cli import main\n"
        f"sys.exit(main(['sim', '--config', '{PKG.parent / 'config' / 'dmr_circle.yaml'}', "
        f"'--duration', '0.2', '--no-plots', '--quiet', '--out', '{tmp_path}']))\n")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 0, done.stderr
    assert (tmp_path / "metrics.json").exists()


# --- the package's own import graph ------------------------------------------------------------
# Each part may import only parts of a lower layer (or itself). Every import counts, also the
# ones inside functions: a lazy import still couples the layers.
LAYERS = [
    ["__init__", "core", "limits"],
    ["params", "topics", "progress", "safe_json"],
    ["factory"],
    ["offline", "warmup", "bag", "plots"],
    ["analysis", "sweep", "nodes"],
    ["runner", "tune", "identify"],
    ["commands"],
    ["cli"],
]
RANK = {part: i for i, layer in enumerate(LAYERS) for part in layer}


def _module(path: Path) -> str:
    parts = list(path.relative_to(PKG.parent).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _graph() -> dict[str, set[str]]:
    """Module -> the package modules it imports (``from pkg import mod`` names the module)."""
    modules = {_module(f): f for f in PKG.rglob("*.py")}
    graph: dict[str, set[str]] = {}
    for name, path in modules.items():
        deps: set[str] = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                deps.update(a.name for a in node.names if a.name.startswith("arnnedvsc_ros"))
            elif isinstance(node, ast.ImportFrom) and (node.module or "").startswith(
                    "arnnedvsc_ros"):
                for a in node.names:
                    sub = f"{node.module}.{a.name}"
                    deps.add(sub if sub in modules else node.module)
        graph[name] = {d for d in deps if d in modules and d != name}
    return graph


def _part(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "__init__"


def test_every_part_has_a_layer():
    parts = {_part(m) for m in _graph()}
    assert parts - set(RANK) == set(), "add the new part of the package to LAYERS"


def test_imports_only_go_down_the_layers():
    bad = sorted(f"{m} imports {d}" for m, deps in _graph().items() for d in deps
                 if _part(m) != _part(d) and RANK[_part(d)] >= RANK[_part(m)])
    assert bad == []


def test_the_named_couplings_are_gone():
    """What issue 12 found: bag/analysis reading node modules, report and bench commands."""
    graph = _graph()
    for m, deps in graph.items():
        if _part(m) in ("bag", "analysis"):
            assert not {d for d in deps if _part(d) in ("nodes", "commands")}, m
    assert "arnnedvsc_ros.topics" in graph["arnnedvsc_ros.nodes.wire"]
    assert "arnnedvsc_ros.topics" in graph["arnnedvsc_ros.analysis.load"]


def test_no_import_cycles():
    graph = _graph()
    seen: dict[str, int] = {}  # 1 = on the current path, 2 = done
    cycles: list[list[str]] = []

    def visit(node: str, path: list[str]) -> None:
        seen[node] = 1
        for dep in sorted(graph[node]):
            if seen.get(dep) == 1:
                cycles.append([*path[path.index(dep):], dep])
            elif dep not in seen:
                visit(dep, [*path, dep])
        seen[node] = 2

    for node in sorted(graph):
        if node not in seen:
            visit(node, [node])
    assert cycles == []


# The parameter package in its own order: what a parameter is, the table, the rules between
# parameters, then what reads presets; the values derived from a set need only the law. The
# derived gains (gains) read the table, and the rules check them.
PARAMS_ORDER = ["param", "schema", "gains", "rules", "presets"]


def test_the_parameter_package_keeps_its_order():
    graph = _graph()
    mods = {m.split(".")[2]: deps for m, deps in graph.items()
            if m.startswith("arnnedvsc_ros.params.")}
    assert set(PARAMS_ORDER) | {"derived"} <= set(mods), "the parameter package's files moved"
    bad = []
    for m, deps in mods.items():
        for d in deps:
            if not d.startswith("arnnedvsc_ros.params."):
                continue
            dep = d.split(".")[2]
            if m == "derived" or dep == "derived" or (
                    PARAMS_ORDER.index(dep) >= PARAMS_ORDER.index(m)):
                bad.append(f"params.{m} imports params.{dep}")
    assert bad == []


# core/ in its own layers: the compile helper; the plants and the network; the law over them;
# the references (an excitation answers as a law does); the loops around a law; whole runs.
CORE_LAYERS = [["__init__", "jit"], ["plants", "network"], ["law"], ["references"], ["loops"],
               ["simulation"]]
CORE_RANK = {part: i for i, layer in enumerate(CORE_LAYERS) for part in layer}


def _core_part(module: str) -> str:
    parts = module.split(".")
    return parts[2] if len(parts) > 2 else "__init__"


def test_core_folders_keep_their_order():
    graph = _graph()
    core = {m: deps for m, deps in graph.items() if m.startswith("arnnedvsc_ros.core")}
    parts = {_core_part(m) for m in core}
    assert parts == set(CORE_RANK), "add the new folder of core/ to CORE_LAYERS"
    bad = sorted(f"{m} imports {d}" for m, deps in core.items() for d in deps
                 if d.startswith("arnnedvsc_ros.core") and _core_part(m) != _core_part(d)
                 and CORE_RANK[_core_part(d)] >= CORE_RANK[_core_part(m)])
    assert bad == []
