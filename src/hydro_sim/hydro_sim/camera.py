"""The simulated eye-in-hand RGB-D camera of seed 003 (§2.1, §5): a pinhole renderer of the ArUco
target scene (no rclpy).

The scene: a floor plane at the target's height (mid-grey, infinite) with the marker lying flat on it,
facing up (+z of the base), its centre at the target position and its x axis at ``marker.yaw`` from
the base's x axis; rays that miss the floor see a light "sky". The camera's pose is
:class:`hydro_dynamics.eye_in_hand.EyeInHand`'s (seed eq. 3–4), its intrinsics K (no distortion).

* Colour (``rgb8``): the marker texture — ``cv2.aruco.generateImageMarker`` (black square with its
  one-bit black border, ``marker.size`` wide) inside a white quiet border (``marker.border``), as a
  printed marker has — is warped into the image by the homography H = K·[r1 r2 t]·A of the marker
  plane (A: texel → plane coordinates, [r1 r2 t] the first two columns and translation of
  camera_T_marker), bilinear (``cv2.warpPerspective``, only over the marker's bounding box). The
  texture is generated at the resolution whose texel is about one image pixel at the marker
  (a mip level per integer texels-per-cell, cached), so bilinear sampling neither aliases (texels
  much smaller than pixels) nor blurs the edges (much larger): every edge is an anti-aliased ramp
  about one pixel wide centred on the true edge. Pixel centres are at integer coordinates, as in
  ``cv2.projectPoints`` with this K.
* Depth (``32FC1``, m): the z-depth along the optical axis (the ROS convention) of the floor plane —
  and of the marker, which lies in it — in closed form: a pixel's ray K⁻¹[u, v, 1] (z = 1) meets the
  plane z_base = h at depth λ = (h − t_z)/(R₂·K⁻¹[u, v, 1]), R₂ the base-z row of base_R_camera,
  linear in u and v in the denominator. 0 where the ray misses the plane or λ is outside
  ``camera.depth_range`` (no return, as RGB-D drivers report it).
* Options (``camera`` section, all off by default): Gaussian blur σ (px) then Gaussian pixel noise σ
  (grey levels, the same in the three channels: the scene is grey), depth noise σ (m, on valid
  pixels), dropped frames (probability). Each frame's randomness is drawn from generators keyed by
  (``camera.seed``, frame index, stream) — separate streams for the drop decision, the pixel and the
  depth noise — so a frame re-rendered from the same state is the same image, and runs are
  deterministic. The noise comes from OpenCV's thread-local generator, seeded per frame and stream
  (cv2.randn is 6× faster than numpy's normal generator), the pixel noise rounded to grey levels.

The marker is drawn only when all its corners are in front of the camera (z > 1 cm) and the camera
is on its printed side; the floor and depth are drawn in any case.
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import cv2
import numpy as np

from hydro_common.errors import ModelError
from hydro_common.schema import validate
from hydro_dynamics.eye_in_hand import (Camera, EyeInHand, Marker, aruco_dictionary, base_T_marker, marker_corners,
                                        steps_per_frame)
from hydro_dynamics.target_motion import make_target

FLOOR, SKY, BLACK, WHITE = 128, 200, 20, 235        # grey levels of the scene (no clipping of noise)
NEAR = 0.01                                          # m: marker corners closer than this: not drawn
MAX_TEXELS_PER_CELL = 64


@dataclass
class Frame:
    """One rendered frame: images and the ground truth they were rendered from."""
    index: int
    rgb: np.ndarray                 # (H, W, 3) uint8
    depth: np.ndarray               # (H, W) float32, m, 0 = no return
    base_T_camera: np.ndarray       # 4×4
    camera_T_marker: np.ndarray     # 4×4
    corners: np.ndarray | None      # (4, 2) px, the black square's corners (ArUco order), None if not drawn


class MarkerTexture:
    """The printed marker at a chosen resolution: ``image(k)`` has k texels per marker cell."""

    def __init__(self, marker: Marker):
        self.marker = validate(Marker, marker, "marker")
        self.dictionary = aruco_dictionary(self.marker.dictionary)
        self.bits = int(self.dictionary.markerSize)
        if not 0 <= self.marker.id < self.dictionary.bytesList.shape[0]:
            raise ModelError(f"marker.id: {self.marker.id} is not in {self.marker.dictionary} "
                             f"(ids 0 … {self.dictionary.bytesList.shape[0] - 1})")
        self.cells = self.bits + 2                  # with the one-bit black border
        self.border_cells = self.marker.border / (self.marker.size / self.cells)
        self._cache: dict[int, tuple[np.ndarray, np.ndarray]] = {}

    def image(self, k: int) -> tuple[np.ndarray, np.ndarray]:
        """(texture uint8 (N, N), A 3×3: texel (col, row, 1) → marker plane (x, y, 1), m)."""
        k = int(min(max(k, 1), MAX_TEXELS_PER_CELL))
        if k not in self._cache:
            inner = self.cells * k
            code = cv2.aruco.generateImageMarker(self.dictionary, self.marker.id, inner, borderBits=1)
            pad = int(round(self.border_cells * k))
            tex = np.full((inner + 2 * pad, inner + 2 * pad), WHITE, np.uint8)
            tex[pad:pad + inner, pad:pad + inner] = np.where(code > 127, WHITE, BLACK)
            n = tex.shape[0]
            side = self.marker.size * n / inner      # the texture's side in metres (exact texel count)
            # texel centres at integers: texel c spans [c − ½, c + ½]; the texture spans [−½, n − ½]
            A = np.array([[side / n, 0.0, side * (0.5 / n - 0.5)],
                          [0.0, -side / n, side * (0.5 - 0.5 / n)],
                          [0.0, 0.0, 1.0]])
            self._cache[k] = (tex, A)
        return self._cache[k]


class RgbdCamera:
    """Renders the colour and depth images of the marker scene from the arm's pose (see module doc)."""

    def __init__(self, eye: EyeInHand, marker: Marker, options: Camera | None = None):
        self.eye = eye
        self.options = validate(Camera, options if options is not None else eye.camera, "camera")
        self.texture = MarkerTexture(marker)
        self.marker = self.texture.marker
        self.K = eye.K
        self.width, self.height = eye.width, eye.height
        self.near, self.far = (float(x) for x in self.options.depth_range)
        if not 0.0 <= self.near < self.far:
            raise ModelError(f"camera.depth_range: need 0 ≤ near < far, got {list(self.options.depth_range)}")
        self._u = ((np.arange(self.width) - self.K[0, 2]) / self.K[0, 0]).astype(np.float32)
        self._v = ((np.arange(self.height) - self.K[1, 2]) / self.K[1, 1]).astype(np.float32)
        self._below_near = float(np.nextafter(np.float32(self.near), np.float32(-1.0)))
        self.corners_3d = marker_corners(self.marker.size)

    # -- randomness -------------------------------------------------------------------------------
    def dropped(self, index: int) -> bool:
        """Whether frame ``index`` is dropped (deterministic per (seed, index))."""
        p = self.options.drop_probability
        if p <= 0.0:
            return False
        return bool(np.random.default_rng([self.options.seed & 0xFFFFFFFF, index, 0]).random() < p)

    def _seed(self, index: int, stream: int) -> None:
        """Seed OpenCV's (thread-local) generator for one stream of frame ``index``: cv2.randn is
        6× faster than numpy's normal generator here (0.6 against 3.9 ms for 640×480)."""
        key = np.random.default_rng([self.options.seed & 0xFFFFFFFF, index, stream]).integers(1, 2**31 - 1)
        cv2.setRNGSeed(int(key))

    # -- rendering ---------------------------------------------------------------------------------
    def render(self, q, target_position, index: int = 0) -> Frame | None:
        """Frame ``index`` from joint angles q with the target at ``target_position`` (base frame);
        None if the frame is dropped."""
        if self.dropped(index):
            return None
        return self.render_pose(self.eye.base_T_camera(q), base_T_marker(target_position, self.marker.yaw), index)

    def render_pose(self, base_T_camera, base_T_marker, index: int = 0) -> Frame:
        """The frame seen from any camera pose (base_T_camera 4×4) of a marker pose (4×4, lying on the
        floor z_base = its z); no drop decision."""
        base_T_camera = np.asarray(base_T_camera, dtype=float)
        base_T_marker = np.asarray(base_T_marker, dtype=float)
        depth, hit = self._floor_depth(base_T_camera, base_T_marker[2, 3])
        grey = np.full((self.height, self.width), FLOOR, np.uint8)
        camera_T_marker = np.linalg.solve(base_T_camera, base_T_marker)
        corners = self._draw_marker(grey, camera_T_marker)
        if hit is not None:                # the horizon is in view: sky, and no marker where no floor is
            grey[~hit] = SKY
        opts = self.options
        if opts.blur > 0.0:
            grey = cv2.GaussianBlur(grey, (0, 0), opts.blur)
        if opts.pixel_noise > 0.0:
            self._seed(index, 1)
            noise = cv2.randn(np.empty(grey.shape, np.int16), 0.0, opts.pixel_noise)   # rounded to grey levels
            grey = cv2.add(grey, noise, dtype=cv2.CV_8U)             # saturating
        if opts.depth_noise > 0.0:
            self._seed(index, 2)
            noise = cv2.randn(np.empty(depth.shape, np.float32), 0.0, opts.depth_noise)
            cv2.add(depth, noise, dst=depth, mask=(depth > 0.0).view(np.uint8))   # valid pixels only
            cv2.threshold(depth, 0.0, 0.0, cv2.THRESH_TOZERO, dst=depth)         # never negative
        rgb = cv2.cvtColor(grey, cv2.COLOR_GRAY2RGB)
        return Frame(index, rgb, depth, base_T_camera, camera_T_marker, corners)

    def _floor_depth(self, base_T_camera, height: float) -> tuple[np.ndarray, np.ndarray | None]:
        """(z-depth image float32 with 0 = no return, mask of the pixels whose ray meets the floor
        ahead, or None when all do). The inverse depth R₂·K⁻¹[u, v, 1]/(h − t_z) is linear in u and v
        (an outer sum), its reciprocal and the range cut are OpenCV calls: ≈ 0.5 ms for 640×480."""
        R, t = base_T_camera[:3, :3], base_T_camera[:3, 3]
        dz = height - t[2]
        if dz == 0.0:                                 # the camera in the plane: no ray meets it ahead
            return np.zeros((self.height, self.width), np.float32), np.zeros((self.height, self.width), bool)
        r2 = (R[2] / dz).astype(np.float32)
        inv = np.add.outer(r2[1] * self._v, r2[0] * self._u + r2[2])
        depth = cv2.divide(1.0, inv)                  # +inf where inv = 0, negative behind the camera
        cv2.threshold(depth, self.far, 0.0, cv2.THRESH_TOZERO_INV, dst=depth)    # > far (and inf) → 0
        cv2.threshold(depth, self._below_near, 0.0, cv2.THRESH_TOZERO, dst=depth)  # < near (and < 0) → 0
        hit = None if inv.min() > 0.0 else inv > 0.0
        return depth, hit

    def _draw_marker(self, grey: np.ndarray, camera_T_marker: np.ndarray) -> np.ndarray | None:
        """Warp the marker texture into ``grey`` (in place); the black square's corners (px) or None."""
        R, t = camera_T_marker[:3, :3], camera_T_marker[:3, 3]
        if (R[:, 2] @ -t) <= 0.0:                     # the camera is behind the print
            return None
        if np.any((self.corners_3d @ R.T + t)[:, 2] <= NEAR):
            return None
        corners = self.eye.project(self.corners_3d @ R.T + t)
        # the resolution: about one texel per image pixel along the black square's sides
        side = np.mean(np.linalg.norm(np.roll(corners, -1, axis=0) - corners, axis=1))
        tex, A = self.texture.image(int(round(side / self.texture.cells)))
        n = tex.shape[0]
        outline = (A @ np.array([[-0.5, -0.5, 1], [n - 0.5, -0.5, 1], [n - 0.5, n - 0.5, 1], [-0.5, n - 0.5, 1]]).T).T
        cam = np.c_[outline[:, :2], np.zeros(4)] @ R.T + t
        if np.any(cam[:, 2] <= NEAR):
            return None
        outline_px = self.eye.project(cam)
        x0, y0 = np.floor(outline_px.min(axis=0)).astype(int) - 1
        x1, y1 = np.ceil(outline_px.max(axis=0)).astype(int) + 2
        x0, y0 = max(x0, 0), max(y0, 0)
        x1, y1 = min(x1, self.width), min(y1, self.height)
        if x0 >= x1 or y0 >= y1:                     # out of view
            return corners
        H = self.K @ np.c_[R[:, 0], R[:, 1], t] @ A
        H = np.array([[1.0, 0.0, -x0], [0.0, 1.0, -y0], [0.0, 0.0, 1.0]]) @ H
        roi = np.ascontiguousarray(grey[y0:y1, x0:x1])
        cv2.warpPerspective(tex, H, (x1 - x0, y1 - y0), dst=roi, flags=cv2.INTER_LINEAR,
                            borderMode=cv2.BORDER_TRANSPARENT)
        grey[y0:y1, x0:x1] = roi
        return corners


class CameraRig:
    """The simulated eye-in-hand camera as camera_node runs it: the true camera mount (no calibration
    errors) on ``robot``, the marker and the target's motion of a vision config, a frame every
    ``every`` plant steps. ``render(step, q)`` → (target position, Frame or None if dropped) of frame
    step // every at t = step / rate, counted and timed (:meth:`stats`)."""

    def __init__(self, config, robot, rate: float, motion: str | None = None):
        self.config, self.rate = config, float(rate)
        self.every = steps_per_frame(config.camera, self.rate)
        self.eye = EyeInHand(config.camera, robot)
        self.camera = RgbdCamera(self.eye, config.marker)
        self.target = make_target(config.target, motion)
        self.frames = self.dropped = self.published = 0
        self.render_time = self.publish_time = 0.0

    def render(self, step: int, q):
        tic = time.perf_counter()
        target = self.target.position(step / self.rate)
        frame = self.camera.render(q, target, step // self.every)
        self.frames, self.dropped = self.frames + 1, self.dropped + (frame is None)
        self.render_time += time.perf_counter() - tic
        return target, frame

    def stats(self) -> dict:
        return {"frames rendered": self.frames, "frames dropped": self.dropped, "frames published": self.published,
                "render ms (mean)": f"{1e3 * self.render_time / max(self.frames, 1):.3f}",
                "publish ms (mean)": f"{1e3 * self.publish_time / max(self.published, 1):.3f}"}
