"""The eye-in-hand camera of seed 003 (§2.1, eq. 3–4): the vision config, the camera's pose on the arm
and its intrinsics — the geometry shared by the simulated camera (hydro_sim.camera) and the target
estimator (hydro_vision.marker). No rclpy, no OpenCV.

``load_vision_config("pbvs_arm5")`` reads and validates ``config/vision/pbvs_arm5.yaml`` (the
``camera``, ``marker`` and ``target`` sections here; ``planner`` is kept as a mapping for
hydro_vision). :class:`EyeInHand` gives

* ``base_T_frame4(q)``: D-H frame 4 — the placement of joint ``camera.frame_joint`` (``gripper``) in
  the world, ``oMi[parent] · jointPlacement``: it moves with q1 … q4, not with the gripper roll q5,
  and its z axis is the gripper's pointing direction (the end frame is base_T_frame4 · T(0, 0, a4));
* ``base_T_camera(q) = base_T_frame4(q) · ⁴T_camera`` with ⁴T_camera = T(d_cam, 0, h_cam) (eq. 3–4);
  the camera's axes are frame 4's, OpenCV's convention (z = optical axis, x right, y down);
* ``K``, the pinhole intrinsics.

A model with calibration errors (seed §5.3: joint offsets and a camera pose error) is what a
miscalibrated estimator believes: ``EyeInHand(..., joint_offsets=δq, camera_error=(δt, δr))`` gives
base_T_camera(q) = base_T_frame4(q + δq) · ⁴T_camera · T(δt) · R(δr) (δr a rotation vector in the
camera frame); the simulator renders with the true model (no errors).
"""
from __future__ import annotations

from pathlib import Path
from typing import Any, Literal

import numpy as np
import pinocchio as pin
import yaml
from hydro_common.errors import ModelError
from hydro_common.paths import config_directory
from hydro_common.schema import Number, Schema, Vector, field, validate

from .robot import load_robot


# -- the config (config/vision/<robot>.yaml) ----------------------------------------------------------
class CalibrationError(Schema):
    """The calibration errors of the seed's simulations (§5.3), applied only when asked for."""
    joint_offsets: list[Number] = field([], unit="rad", desc="added to q1 … q4 (or q1 … q5) in the believed model")
    translation: Vector(3) = field([0.0, 0.0, 0.0], unit="m", desc="camera position error, camera frame")
    rotation: Vector(3) = field([0.0, 0.0, 0.0], unit="rad", desc="camera orientation error, rotation vector in the camera frame")


class Camera(Schema):
    """The eye-in-hand RGB-D camera: mount (eq. 3), intrinsics, rate and render options."""
    frame_joint: str = field("gripper", desc="the joint whose placement is D-H frame 4")
    d_cam: Number = field(unit="m", desc="⁴T_camera x offset (eq. 3)")
    h_cam: Number = field(unit="m", desc="⁴T_camera z offset (eq. 3)")
    width: int = field(gt=0, unit="px", desc="image width")
    height: int = field(gt=0, unit="px", desc="image height")
    fx: Number = field(gt=0, unit="px", desc="focal length x")
    fy: Number = field(gt=0, unit="px", desc="focal length y")
    cx: Number = field(unit="px", desc="principal point x")
    cy: Number = field(unit="px", desc="principal point y")
    rate: Number = field(gt=0, unit="Hz", desc="frame rate")
    depth_range: Vector(2) = field(unit="m", desc="[near, far]: outside it the depth image holds 0")
    pixel_noise: Number = field(0.0, ge=0, unit="grey levels", desc="Gaussian pixel noise σ")
    depth_noise: Number = field(0.0, ge=0, unit="m", desc="Gaussian depth noise σ")
    blur: Number = field(0.0, ge=0, unit="px", desc="Gaussian blur σ")
    drop_probability: Number = field(0.0, ge=0, le=1, unit="—", desc="probability that a frame is dropped")
    seed: int = field(0, desc="seed of the render noise and the dropped frames (per frame index)")
    calibration_error: CalibrationError = field(CalibrationError(), desc="the seed's calibration errors")


class Marker(Schema):
    """The ArUco target."""
    dictionary: str = field(desc="OpenCV predefined dictionary, e.g. DICT_4X4_50")
    id: int = field(ge=0, desc="marker id")
    size: Number = field(gt=0, unit="m", desc="side of the black square")
    border: Number = field(0.02, ge=0, unit="m", desc="white quiet border around the black square")
    yaw: Number = field(0.0, unit="rad", desc="rotation about the vertical (0: marker x = base x)")


class Target(Schema):
    """The target's motion (seed eq. 49, 50)."""
    motion: Literal["wc1", "wc1_continuous", "wc2", "static"] = field(desc="target motion")
    static_position: Vector(3) = field(unit="m", desc="static target; wc1's resting point")
    circle_centre: Vector(3) = field([0.10, 0.65, -0.70], unit="m", desc="centre of wc1/wc2's circle")
    circle_radius: Number = field(0.05, ge=0, unit="m", desc="radius of the circle")
    angular_rate: Number = field(0.2 * np.pi, unit="rad/s", desc="ω of the circle (0.2π: 10 s a turn)")
    hold_time: Number = field(10.0, ge=0, unit="s", desc="wc1: the circle until then, then static_position")
    noise: Number = field(0.0, ge=0, unit="m", desc="wc2: bound of the positioning noise n(t), per axis")
    noise_period: Number = field(0.05, gt=0, unit="s", desc="wc2: the noise is a new sample every period")
    seed: int = field(0, desc="seed of wc2's noise")


class VisionConfig(Schema):
    """config/vision/<robot>.yaml."""
    robot: str = field(desc="config/robots name")
    camera: Camera = field(desc="the eye-in-hand camera")
    marker: Marker = field(desc="the ArUco target")
    target: Target = field(desc="the target motion")
    planner: dict[str, Any] = field({}, desc="the PBVS planner's parameters (checked by hydro_vision)")


def vision_config_path(name: str | Path = "pbvs_arm5") -> Path:
    """``config/vision/<name>.yaml``, or ``name`` itself if it is a YAML path."""
    path = Path(name)
    if path.suffix not in (".yaml", ".yml"):
        path = config_directory() / "vision" / f"{name}.yaml"
    if not path.is_file():
        raise ModelError(f"vision config {name!r}: no file {path}")
    return path


def load_vision_config(name: str | Path = "pbvs_arm5", overrides: dict | None = None) -> VisionConfig:
    """The validated vision config (errors name the file and the key); ``overrides``: a nested
    mapping merged over the file first, e.g. ``{"target": {"motion": "static"}}``."""
    path = vision_config_path(name)
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise ModelError(f"{path}: not valid YAML: {exc}") from None
    if overrides:
        data = _merge(data, overrides)
    return validate(VisionConfig, data, str(path))


def _merge(base, extra):
    if isinstance(base, dict) and isinstance(extra, dict):
        out = dict(base)
        for key, value in extra.items():
            out[key] = _merge(base.get(key), value) if key in base else value
        return out
    return extra


# -- geometry ----------------------------------------------------------------------------------------------
def transform(rotation=None, translation=(0.0, 0.0, 0.0)) -> np.ndarray:
    """4×4 homogeneous transform from a 3×3 rotation (default identity) and a translation."""
    T = np.eye(4)
    if rotation is not None:
        T[:3, :3] = rotation
    T[:3, 3] = translation
    return T


def rotation_vector(rvec) -> np.ndarray:
    """3×3 rotation of a rotation vector (axis · angle, rad): exp of its skew matrix."""
    return pin.exp3(np.asarray(rvec, dtype=float))


def marker_corners(size: float) -> np.ndarray:
    """The 4 corners (4, 3) of the black square in the marker frame (x right, y up, z out of the
    print), in ArUco's order: top-left, top-right, bottom-right, bottom-left — the object points of
    ``cv2.SOLVEPNP_IPPE_SQUARE``."""
    s = size / 2.0
    return np.array([[-s, s, 0.0], [s, s, 0.0], [s, -s, 0.0], [-s, -s, 0.0]])


def base_T_marker(target_position, yaw: float = 0.0) -> np.ndarray:
    """The marker lying flat, facing up (+z of the base), centred at the target, turned by ``yaw``
    about the vertical."""
    c, s = np.cos(yaw), np.sin(yaw)
    return transform(np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]), target_position)


def aruco_dictionary(name: str):
    """OpenCV's predefined ArUco dictionary of a name such as ``DICT_4X4_50`` (imports cv2 only
    when called: the rest of this module needs no OpenCV); ModelError if unknown."""
    import cv2  # deferred: OpenCV, only for the marker dictionary (the rest needs none)
    code = getattr(cv2.aruco, name, None) if name.startswith("DICT_") else None
    if not isinstance(code, int):
        known = ", ".join(n for n in dir(cv2.aruco) if n.startswith("DICT_"))
        raise ModelError(f"marker.dictionary: unknown ArUco dictionary {name!r} (OpenCV has {known})")
    return cv2.aruco.getPredefinedDictionary(code)


def steps_per_frame(camera: Camera, rate: float) -> int:
    """N = rate / camera.rate plant steps per frame; ValueError unless it is a whole number ≥ 1."""
    ratio = rate / camera.rate
    if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
        raise ValueError(f"parameter 'rate' = {rate:g}: camera.rate {camera.rate:g} Hz must divide it "
                         f"(a frame every whole number of steps)")
    return int(round(ratio))


def intrinsics(camera: Camera) -> np.ndarray:
    """The pinhole matrix K = [[fx, 0, cx], [0, fy, cy], [0, 0, 1]] (pixel centres at integers)."""
    return np.array([[camera.fx, 0.0, camera.cx], [0.0, camera.fy, camera.cy], [0.0, 0.0, 1.0]])


class EyeInHand:
    """Camera pose on the arm (eq. 3–4) and intrinsics; optionally with calibration errors."""

    def __init__(self, camera: Camera | dict, robot, joint_offsets=None, camera_error=None):
        self.camera = validate(Camera, camera, "camera")
        self.robot = robot
        self.model = robot.model
        self.data = robot.model.createData()          # its own: robot.data is shared with others
        joint = self.camera.frame_joint
        if not self.model.existJointName(joint):
            raise ModelError(f"camera.frame_joint: no joint '{joint}' in {robot.name} "
                             f"(joints: {', '.join(robot.joint_names)})")
        self._joint = self.model.getJointId(joint)
        self._parent = self.model.parents[self._joint]
        self._placement = self.model.jointPlacements[self._joint].homogeneous.copy()
        self.K = intrinsics(self.camera)
        self.K_inv = np.linalg.inv(self.K)
        self.width, self.height = self.camera.width, self.camera.height
        self.frame4_T_camera_nominal = transform(translation=(self.camera.d_cam, 0.0, self.camera.h_cam))
        offsets = np.zeros(robot.nq)
        if joint_offsets is not None and len(joint_offsets):
            given = np.asarray(joint_offsets, dtype=float)
            if given.ndim != 1 or len(given) > robot.nq or not np.all(np.isfinite(given)):
                raise ModelError(f"joint_offsets: need up to {robot.nq} finite values, got {list(given)}")
            offsets[:len(given)] = given
        self.joint_offsets = offsets
        self.frame4_T_camera = self.frame4_T_camera_nominal.copy()
        if camera_error is not None:
            dt, dr = (np.asarray(v, dtype=float) for v in camera_error)
            if dt.shape != (3,) or dr.shape != (3,) or not (np.all(np.isfinite(dt)) and np.all(np.isfinite(dr))):
                raise ModelError(f"camera_error: need (translation[3], rotation vector[3]), got {camera_error}")
            self.frame4_T_camera = self.frame4_T_camera @ transform(rotation_vector(dr), dt)

    @classmethod
    def from_config(cls, config: VisionConfig, robot=None, calibration_error: bool = False) -> "EyeInHand":
        """The true camera (``calibration_error=False``) or the miscalibrated belief of the config's
        ``camera.calibration_error``; ``robot`` defaults to ``load_robot(config.robot)``."""
        if robot is None:
            robot = load_robot(config.robot)
        if not calibration_error:
            return cls(config.camera, robot)
        err = config.camera.calibration_error
        return cls(config.camera, robot, joint_offsets=err.joint_offsets,
                   camera_error=(err.translation, err.rotation))

    def base_T_frame4(self, q) -> np.ndarray:
        """4×4 pose of D-H frame 4 (the placement of joint ``frame_joint``) in the base frame."""
        q = np.asarray(q, dtype=float) + self.joint_offsets
        if q.shape != (self.model.nq,):
            raise ValueError(f"q needs {self.model.nq} values, got shape {q.shape}")
        pin.forwardKinematics(self.model, self.data, q)
        return self.data.oMi[self._parent].homogeneous @ self._placement

    def base_T_camera(self, q) -> np.ndarray:
        """4×4 pose of the camera in the base frame, seed eq. 4: base_T_frame4(q) · ⁴T_camera."""
        return self.base_T_frame4(q) @ self.frame4_T_camera

    def project(self, camera_T_points) -> np.ndarray:
        """Pixel coordinates (N, 2) of points (N, 3) given in the camera frame (no distortion)."""
        p = np.asarray(camera_T_points, dtype=float).reshape(-1, 3)
        uvw = p @ self.K.T
        return uvw[:, :2] / uvw[:, 2:3]
