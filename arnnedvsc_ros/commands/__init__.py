"""Subcommands of ``arnnedvsc``. Each module defines NAME, HELP, add_arguments(parser), run(args).

Modules are imported only when the parser is built; keep their top-level imports light
(no rclpy at import time: the offline commands must work without it).
"""

COMMANDS: list[str] = [
    "sim",
    "run",
    "reproduce",
    "bench",
    "sweep",
    "tune",
    "robustness",
    "params_cmd",
    "bag_cmd",
    "analyze",
    "replay",
    "resim",
    "identify",
]
