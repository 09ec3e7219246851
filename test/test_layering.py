"""The layering the design promises: the math and the bag tools never need a ROS runtime."""

import ast
import subprocess
import sys
from pathlib import Path

PKG = Path(__file__).resolve().parents[1] / "arnnedvsc_ros"
NO_ROS = ["core", "bag", "analysis", "sweep", "params.py", "factory.py", "plots.py"]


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
