"""ament_python package setup for arnnedvsc_ros.

rclpy and the ROS message packages are deliberately *not* in
``install_requires``: in a ROS workspace they come from the system. In a plain
venv the Makefile installs them from ``requirements/ros-wheels.txt``.
"""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = "arnnedvsc_ros"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test", "test.*", "benchmarks"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/launch", glob("launch/*.launch.py")),
        (f"share/{PACKAGE}/config", glob("config/*.yaml")),
        (f"share/{PACKAGE}/config/robots", glob("config/robots/*.yaml")),
    ],
    python_requires=">=3.11",
    install_requires=[
        "numpy>=1.26",
        "scipy>=1.11",
        "pyyaml>=6",
        "matplotlib>=3.8",
        "rosbags>=0.10,<0.12",
        "mcap>=1.2",
        # the compiled step kernels (core/jit.py); llvmlite is numba's compiler backend
        "numba==0.68.1",
        "llvmlite==0.50.0",
    ],
    extras_require={
        # `arnnedvsc sweep --scheduler ADDRESS` runs on a Dask cluster.
        "distributed": ["distributed>=2024.1"],
        # `arnnedvsc tune`: Optuna studies; cmaes for --sampler cmaes.
        "tune": ["optuna==5.0.0", "cmaes==0.13.1"],
        # setuptools no longer knows tests_require (it warned on every install): pytest is
        # this extra, pinned in requirements/dev.txt, and a test_depend in package.xml
        "test": ["pytest"],
    },
    zip_safe=True,
    maintainer="arnnedvsc_ros maintainers",
    maintainer_email="maintainers@arnnedvsc.invalid",
    description="ARNNEDVSC (Hwang & Hung 2019) on a differential mobile robot, for ROS 2 Jazzy",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "arnnedvsc = arnnedvsc_ros.cli:main",
            "plant_simulator = arnnedvsc_ros.nodes.plant_simulator:main",
            "trajectory = arnnedvsc_ros.nodes.trajectory:main",
            "controller = arnnedvsc_ros.nodes.controller:main",
            "recorder = arnnedvsc_ros.nodes.recorder:main",
            "robot_controller = arnnedvsc_ros.nodes.robot_controller:main",
            "odometry = arnnedvsc_ros.nodes.odometry:main",
            "command_watchdog = arnnedvsc_ros.nodes.command_watchdog:main",
            "fake_robot = arnnedvsc_ros.nodes.fake_robot:main",
        ],
    },
)
