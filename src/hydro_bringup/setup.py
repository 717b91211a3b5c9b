"""ament_python package hydro_bringup: the shared setup in src/hydro_setup.py, metadata from package.xml."""
import os
import sys

HERE = os.path.dirname(os.path.realpath(__file__))   # resolved: ros2_ws/src -> ../src
sys.path.insert(0, os.path.dirname(HERE))
from hydro_setup import ament_python_package  # noqa: E402

ament_python_package(
    HERE,
    config=["scenarios"],
    launch=True,
    scripts={
        "hydro": "hydro_bringup.cli:main",
        "state_publisher": "hydro_bringup.state_publisher_node:main",
        "valve_signal_node": "hydro_bringup.valve_signal_node:main",
        "view_node": "hydro_bringup.view_node:main",
    },
)
