"""plant_simulator and controller in one process, one executor (an option of ``arnnedvsc run
--one-process``): the state->voltage round trip then costs no process switch. Same nodes,
names, topics and parameters as the separate processes.
"""

from __future__ import annotations

from arnnedvsc_ros.nodes.base import run_node
from arnnedvsc_ros.nodes.controller import Controller
from arnnedvsc_ros.nodes.plant_simulator import PlantSimulator


def main(args=None) -> None:
    import sys

    # the controller first: its subscriptions exist before the plant looks for peers
    sys.exit(run_node([Controller, PlantSimulator], args))


if __name__ == "__main__":
    main()
