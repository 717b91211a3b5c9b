"""ament_python package hydro_common: the shared setup in src/hydro_setup.py, metadata from package.xml."""
import os
import sys

HERE = os.path.dirname(os.path.realpath(__file__))   # resolved: ros2_ws/src -> ../src
sys.path.insert(0, os.path.dirname(HERE))
from hydro_setup import ament_python_package  # noqa: E402

ament_python_package(
    HERE,
    config=["robots", "vision", "dds", "mismatch"],
)
