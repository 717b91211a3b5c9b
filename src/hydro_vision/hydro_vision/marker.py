"""ArUco target detection and pose for PBVS (seed 003 §2.1 eq. 5–7, §3.1; no rclpy).

:class:`MarkerEstimator` finds the configured marker (``cv2.aruco.ArucoDetector``, sub-pixel corner
refinement) and returns a :class:`MarkerDetection`:

* ``corners`` (4, 2) px in ArUco's order (top-left, top-right, bottom-right, bottom-left of the black
  square), refined further by default (``refine="lines"``): each side's edge is located at sample
  points along it (the crossing of the mid level between the inside and outside of a profile across
  the edge, bilinear) and fitted with a straight line (the pinhole keeps lines straight); the
  corners are the intersections of adjacent lines. OpenCV's CORNER_REFINE_SUBPIX alone is biased by
  ≈ 0.1–0.3 px towards the inside on these anti-aliased corners (measured, tests/test_marker.py);
  the line fit removes that (median ≈ 0.02 px).
* ``centre`` px: the intersection of the diagonals — the projection of the square's centre under
  perspective (the mean of the corners is not).
* ``camera_T_marker`` 4×4: ``cv2.solvePnP(..., flags=cv2.SOLVEPNP_IPPE_SQUARE)`` of the corners
  (object points :func:`hydro_dynamics.eye_in_hand.marker_corners`), and its RMS reprojection error.
* ``position`` (3,) m, camera frame: the seed's estimate (§3.1: "the z-axis information is not
  obtained directly from the ArUco image, but is extracted from the depth map"): z from the depth
  image at the centre (median of the valid pixels in a ``depth_window`` square), x and y from the
  centre's pixel ray, eq. 5. **With a z-depth image** (an RGB-D camera's, the ROS ``32FC1``
  convention, what hydro_sim.camera renders) the point is p = z·K⁻¹[u, v, 1]ᵀ — that is what is
  implemented (``depth_kind="z"``). Eq. 5 as printed divides by √(u² + v² + 1), i.e. it normalises
  the ray to unit length, which is right only if d is the range along the ray (a time-of-flight
  distance); with a z-depth it shrinks p by cos(angle off axis) (−16 % at the corner of a 640×480,
  f = 615 px image). And it writes u, v in pixels, where the unit ray needs ‖K⁻¹[u, v, 1]‖.
  ``depth_kind="range"`` implements the seed's form with that norm, for a range image.
* ``found`` False with a ``reason`` when the marker is not seen (or ``position`` None when only
  the depth is missing at its centre).

``base_T_target(base_T_camera, camera_T_target)`` is eq. 7; ``translation(p)`` eq. 6.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np
from hydro_common.schema import validate
from hydro_dynamics.eye_in_hand import Marker, aruco_dictionary, marker_corners, transform


@dataclass
class MarkerDetection:
    """The result of one frame; ``found`` False (and everything else None) if the marker is not seen."""
    found: bool
    reason: str = ""
    id: int | None = None
    corners: np.ndarray | None = None            # (4, 2) px
    centre: np.ndarray | None = None             # (2,) px
    camera_T_marker: np.ndarray | None = None    # 4×4, PnP
    reprojection_error: float | None = None      # px RMS of the PnP pose
    depth: float | None = None                   # m at the centre (median of the window)
    position: np.ndarray | None = None           # (3,) m, camera frame: depth + pixel ray (eq. 5)
    others: list = field(default_factory=list)   # ids of other markers seen

    @property
    def pnp_position(self) -> np.ndarray | None:
        """The marker centre in the camera frame from the PnP pose (m)."""
        return None if self.camera_T_marker is None else self.camera_T_marker[:3, 3].copy()

    @classmethod
    def not_found(cls, reason: str, others=()) -> "MarkerDetection":
        return cls(False, reason, others=list(others))


def translation(p) -> np.ndarray:
    """camera_T_target of eq. 6: a pure translation to the estimated position."""
    return transform(translation=np.asarray(p, dtype=float))


def base_T_target(base_T_camera, camera_T_target) -> np.ndarray:
    """Seed eq. 7: base_T_target = base_T_camera · camera_T_target (4×4 each; a position (3,) for
    camera_T_target is taken as eq. 6's translation)."""
    camera_T_target = np.asarray(camera_T_target, dtype=float)
    if camera_T_target.shape == (3,):
        camera_T_target = translation(camera_T_target)
    return np.asarray(base_T_camera, dtype=float) @ camera_T_target


def point_from_depth(K_inv, u: float, v: float, d: float, kind: str = "z") -> np.ndarray:
    """The camera-frame point of pixel (u, v) at depth d (seed eq. 5): ``z``: p = d·K⁻¹[u, v, 1]
    (d a z-depth); ``range``: p = d·K⁻¹[u, v, 1]/‖K⁻¹[u, v, 1]‖ (d a range along the ray)."""
    ray = np.asarray(K_inv, dtype=float) @ np.array([u, v, 1.0])
    if kind == "z":
        return d * ray / ray[2]
    if kind == "range":
        return d * ray / np.linalg.norm(ray)
    raise ValueError(f"depth kind must be 'z' or 'range', got {kind!r}")


def diagonal_intersection(corners) -> np.ndarray:
    """The intersection of the quadrilateral's diagonals (0–2, 1–3), px."""
    c = np.asarray(corners, dtype=float)
    l1 = np.cross(np.r_[c[0], 1.0], np.r_[c[2], 1.0])
    l2 = np.cross(np.r_[c[1], 1.0], np.r_[c[3], 1.0])
    x = np.cross(l1, l2)
    return x[:2] / x[2]


class MarkerEstimator:
    """Detects ``marker`` (the config's ``marker`` section) in images of a camera with intrinsics K."""

    def __init__(self, K, marker: Marker, refine: str = "lines", depth_window: int = 5,
                 depth_kind: str = "z"):
        self.marker = validate(Marker, marker, "marker")
        self.K = np.asarray(K, dtype=float)
        if self.K.shape != (3, 3) or not np.all(np.isfinite(self.K)) or self.K[0, 0] <= 0 or self.K[1, 1] <= 0:
            raise ValueError(f"K must be a 3×3 pinhole matrix, got {self.K.tolist()}")
        self.K_inv = np.linalg.inv(self.K)
        if refine not in ("lines", "subpix"):
            raise ValueError(f"refine must be 'lines' or 'subpix', got {refine!r}")
        if depth_kind not in ("z", "range"):
            raise ValueError(f"depth_kind must be 'z' or 'range', got {depth_kind!r}")
        if int(depth_window) < 1 or int(depth_window) % 2 == 0:
            raise ValueError(f"depth_window must be an odd number of pixels ≥ 1, got {depth_window}")
        self.refine, self.depth_kind, self.half = refine, depth_kind, int(depth_window) // 2
        self.dictionary = aruco_dictionary(self.marker.dictionary)
        if not 0 <= self.marker.id < self.dictionary.bytesList.shape[0]:
            raise ValueError(f"marker.id: {self.marker.id} is not in {self.marker.dictionary}")
        self.cells = int(self.dictionary.markerSize) + 2
        params = cv2.aruco.DetectorParameters()
        params.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
        params.cornerRefinementWinSize = 5
        params.cornerRefinementMinAccuracy = 0.01
        params.cornerRefinementMaxIterations = 50
        # Tuned on rendered frames (300 random views 0.3–0.9 m, with and without noise σ 8 and blur
        # σ 1.5 px): the quiet border's outline and the black square are nested candidates whose
        # corners are √2·border apart, 0.07 of the square's perimeter here; below OpenCV's default
        # 0.125 its filter kept only the outline, which is dropped when it comes near the image
        # border — 5 % of the markers near the edge of the image were missed. 0.7 of that spacing
        # separates them. A contour ≈ 6–13 px inside the black border from the smallest adaptive
        # threshold window (3 px) then sometimes won over the square (1–2 % wrong corners);
        # windows from 7 px have none, and take half the time on noisy images.
        spacing = np.sqrt(2.0) * self.marker.border / (4.0 * self.marker.size)
        params.minMarkerDistanceRate = float(np.clip(0.7 * spacing, 0.02, 0.125))
        params.adaptiveThreshWinSizeMin = 7
        self.detector = cv2.aruco.ArucoDetector(self.dictionary, params)
        self.object_points = marker_corners(self.marker.size)

    def detect(self, image, depth=None) -> MarkerDetection:
        """The marker in ``image`` (H×W×3 RGB or H×W grey, uint8) and, if given, the z-depth image
        (H×W float32 m, 0 = no return) for the seed's position."""
        image = np.asarray(image)
        grey = cv2.cvtColor(image, cv2.COLOR_RGB2GRAY) if image.ndim == 3 else image
        corners, ids, _ = self.detector.detectMarkers(grey)
        seen = [] if ids is None else [int(i) for i in np.ravel(ids)]
        if self.marker.id not in seen:
            others = sorted(set(seen))
            return MarkerDetection.not_found(f"marker {self.marker.id} not seen"
                                             + (f" (saw {others})" if others else ""), others)
        c = np.asarray(corners[seen.index(self.marker.id)], dtype=float).reshape(4, 2)
        if self.refine == "lines":
            c = refine_corners(grey, c, self.cells)
        ok, rvec, tvec = cv2.solvePnP(self.object_points, c, self.K, None, flags=cv2.SOLVEPNP_IPPE_SQUARE)
        if not ok:
            return MarkerDetection.not_found("solvePnP failed")
        R, _ = cv2.Rodrigues(rvec)
        pose = transform(R, tvec.ravel())
        proj, _ = cv2.projectPoints(self.object_points, rvec, tvec, self.K, None)
        rms = float(np.sqrt(np.mean(np.sum((proj.reshape(4, 2) - c) ** 2, axis=1))))
        centre = diagonal_intersection(c)
        result = MarkerDetection(True, "", self.marker.id, c, centre, pose, rms,
                                 others=sorted(set(seen) - {self.marker.id}))
        if depth is not None:
            d = self.depth_at(depth, centre)
            if d is None:
                result.reason = "no valid depth at the marker centre"
            else:
                result.depth = d
                result.position = point_from_depth(self.K_inv, centre[0], centre[1], d, self.depth_kind)
        return result

    def depth_at(self, depth, uv) -> float | None:
        """Median of the valid (> 0, finite) depths in the window around the pixel nearest ``uv``."""
        depth = np.asarray(depth)
        u, v = int(round(uv[0])), int(round(uv[1]))
        h = self.half
        patch = depth[max(v - h, 0):v + h + 1, max(u - h, 0):u + h + 1]
        valid = patch[np.isfinite(patch) & (patch > 0)]
        return float(np.median(valid)) if valid.size else None


def refine_corners(grey, corners, cells: int, samples: int = 24) -> np.ndarray:
    """Corners (4, 2) of the black square from straight lines fitted to its four edges.

    Along each side (away from the corners) a profile across the edge is sampled (bilinear, ±w px,
    w below one marker cell so that it sees only the black border inside and the quiet border
    outside); the edge is where the profile crosses the mean of its two ends — for an edge blurred
    by any symmetric kernel, its true position. A total-least-squares line through each side's
    edge points (a second pass without the points beyond 3 median deviations), then adjacent lines
    intersected. All four sides at once (one cv2.remap). Falls back to the input corners if a side
    has fewer than 6 edge points or a corner would move more than 2 px."""
    c = np.asarray(corners, dtype=float)
    ends = np.roll(c, -1, axis=0)
    length = np.linalg.norm(ends - c, axis=1)                  # side i: corner i → corner i + 1
    w = float(np.clip(0.4 * length.mean() / cells, 1.0, 4.0))
    step = 0.25
    offsets = np.arange(-w, w + step / 2, step)
    margin = (w + 1.5) / length
    if np.any(margin >= 0.45):
        return c
    tangent = (ends - c) / length[:, None]
    normal = np.c_[-tangent[:, 1], tangent[:, 0]]
    normal *= -np.sign(np.sum(normal * (c.mean(axis=0) - c), axis=1))[:, None]    # outward
    s = margin[:, None] + (1.0 - 2.0 * margin[:, None]) * np.linspace(0.0, 1.0, samples)[None, :]
    base = c[:, None, :] + s[..., None] * (ends - c)[:, None, :]                 # (4, n, 2)
    pts = base[:, :, None, :] + offsets[None, None, :, None] * normal[:, None, None, :]   # (4, n, m, 2)
    # only the marker's neighbourhood, as float32 (cv2.remap samples it bilinearly)
    x0, y0 = np.maximum(np.floor(c.min(axis=0) - w - 3).astype(int), 0)
    x1, y1 = np.ceil(c.max(axis=0) + w + 4).astype(int)
    img = np.asarray(grey[y0:y1, x0:x1], dtype=np.float32)
    maps = (pts - [x0, y0]).reshape(4 * samples, len(offsets), 2).astype(np.float32)
    prof = cv2.remap(img, maps[..., 0], maps[..., 1], cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    prof = prof.astype(float)
    inside, outside = prof[:, :2].mean(axis=1), prof[:, -2:].mean(axis=1)
    level = 0.5 * (inside + outside)
    above = prof >= level[:, None]
    first = np.argmax(above, axis=1)                            # the first sample at or above it
    rows = np.arange(len(first))
    good = (outside - inside > 10.0) & (first > 0) & above[rows, first]    # a dark-to-light edge
    k = np.clip(first, 1, len(offsets) - 1)
    y0_, y1_ = prof[rows, k - 1], prof[rows, k]
    frac = np.where(y1_ > y0_, (level - y0_) / np.maximum(y1_ - y0_, 1e-6), 0.5)
    delta = (offsets[k - 1] + frac * step).reshape(4, samples)
    edge = base + delta[..., None] * normal[:, None, :]                          # (4, n, 2)
    weight = good.reshape(4, samples).astype(float)
    for _ in range(2):
        if np.any(weight.sum(axis=1) < 6):
            return c
        lines, dist = _fit_lines(edge, weight)
        mad = np.array([np.median(np.abs(d[m > 0])) for d, m in zip(dist, weight)]) + 1e-9
        weight = weight * (np.abs(dist) <= 3.0 * 1.4826 * mad[:, None] + 1e-6)
    if np.any(weight.sum(axis=1) < 6):
        return c
    lines, _ = _fit_lines(edge, weight)
    x = np.cross(np.roll(lines, 1, axis=0), lines)            # corner i: sides i − 1 and i
    if np.any(np.abs(x[:, 2]) < 1e-12):
        return c
    out = x[:, :2] / x[:, 2:3]
    if np.max(np.linalg.norm(out - c, axis=1)) > 2.0:
        return c
    return out


def _fit_lines(points, weight):
    """Homogeneous lines (4, 3), (a, b) unit normals, by weighted total least squares of points
    (4, n, 2), and the points' signed distances (4, n)."""
    total = weight.sum(axis=1)
    mean = np.einsum("sn,snk->sk", weight, points) / total[:, None]
    d = points - mean[:, None, :]
    cov = np.einsum("sn,sni,snj->sij", weight, d, d)
    _, vecs = np.linalg.eigh(cov)
    n = vecs[:, :, 0]                                           # the smallest eigenvalue's vector
    lines = np.c_[n, -np.sum(n * mean, axis=1)]
    return lines, np.einsum("snk,sk->sn", d, n)
