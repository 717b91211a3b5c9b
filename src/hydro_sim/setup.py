"""ament_python package hydro_sim: the shared setup in src/hydro_setup.py, metadata from package.xml."""
import os
import sys

HERE = os.path.dirname(os.path.realpath(__file__))   # resolved: ros2_ws/src -> ../src
sys.path.insert(0, os.path.dirname(HERE))
from hydro_setup import ament_python_package  # noqa: E402

ament_python_package(
    HERE,
    scripts={
        "plant_node": "hydro_sim.plant_node:main",
        "camera_node": "hydro_sim.camera_node:main",
    },
)
