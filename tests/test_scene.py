"""What ``hydro view`` draws (hydro_bringup.scene) and the series it plots (hydro_bringup.timeline),
checked against independent references: the plant's own actuator lengths, the triangle-linkage
formula, yourdfpy's forward kinematics of the URDF, the platform's leg model, scipy's rotations and
matplotlib's turbo map."""
import numpy as np
import pinocchio as pin
import pytest
import yourdfpy
from matplotlib import colormaps
from scipy.spatial.transform import Rotation

from hydro_bringup.scene import pressure_color, quaternion, scene_for, z_to
from hydro_bringup.timeline import LiveTimeline, Timeline, _held
from hydro_dynamics.parallel import rotation

ROBOTS = ("hdhsm7", "pbvs_arm5", "platform3")
SERIAL = ("hdhsm7", "pbvs_arm5")
_SCENES = {}


def _scene(name):
    if name not in _SCENES:
        _SCENES[name] = scene_for(name)
    return _SCENES[name]


def _states(scene, n=6, seed=0):
    rng = np.random.default_rng(seed)
    if scene.kind == "platform":
        return [np.array([rng.uniform(0.6, 0.75), *rng.uniform(-0.1, 0.1, 2)]) for _ in range(n)]
    lo, hi = scene.robot.model.lowerPositionLimit, scene.robot.model.upperPositionLimit
    return [rng.uniform(lo, hi) for _ in range(n)]


def _rot(wxyz):
    w, x, y, z = wxyz
    return Rotation.from_quat([x, y, z, w]).as_matrix()


# -- 1. actuator lengths as drawn = the plant's published lengths ------------------------------
@pytest.mark.parametrize("name", ROBOTS)
def test_drawn_stroke_matches_plant(name):
    scene = _scene(name)
    assert scene._cyl, "every machine here has cylinders"
    for q in _states(scene):
        frame = scene.frame(q)
        L, _ = scene.model.actuator_lengths(q, np.zeros_like(q))
        retracted = scene.model.hyd.params.retracted_length
        for i in scene._cyl:
            assert frame.lengths[i] - scene.retracted(i) == pytest.approx(L[i] - retracted[i], abs=1e-9)
            base, eye = frame.pivots[i]
            assert np.linalg.norm(np.asarray(eye) - base) == pytest.approx(frame.lengths[i], abs=1e-12)
        for i in scene._motor:
            assert np.isnan(frame.lengths[i]) and frame.pivots[i] is None


# -- 2. triangle linkages ---------------------------------------------------------------------
def _linkages(scene):
    out = []
    for i, act in enumerate(scene.robot.actuators):
        lk = act.transmission.linkage
        if lk is not None:
            out.append((i, scene.robot.joint_names.index(act.joint), lk))
    return out


@pytest.mark.parametrize("name,expected", [("hdhsm7", {"D2"}), ("pbvs_arm5", {"C2", "C3"})])
def test_linkage_cylinders(name, expected):
    scene = _scene(name)
    links = _linkages(scene)
    assert {scene.actuator_names[i] for i, _, _ in links} == expected
    model = scene.robot.model
    data = model.createData()
    lo, hi = model.lowerPositionLimit, model.upperPositionLimit
    for q in _states(scene, n=3, seed=1):
        for i, j, lk in links:
            bases, eyes_local = [], []
            for qj in np.linspace(lo[j], hi[j], 5):
                qq = q.copy()
                qq[j] = qj
                frame = scene.frame(qq)
                l_ref = np.sqrt(lk.a ** 2 + lk.b ** 2 - 2 * lk.a * lk.b * np.cos(qj + lk.phi0))
                assert frame.lengths[i] == pytest.approx(l_ref, abs=1e-9)
                base, eye = (np.asarray(p) for p in frame.pivots[i])
                pin.forwardKinematics(model, data, qq)
                M = data.oMi[j + 1]
                assert np.linalg.norm(eye - M.translation) == pytest.approx(lk.b, abs=1e-9)
                assert np.linalg.norm(base - M.translation) == pytest.approx(lk.a, abs=1e-9)
                bases.append(base)
                eyes_local.append(M.rotation.T @ (eye - M.translation))
            # the base pivot is fixed on the parent; the rod pivot is fixed in the child frame
            np.testing.assert_allclose(bases, np.repeat(bases[:1], len(bases), 0), atol=1e-9)
            np.testing.assert_allclose(eyes_local, np.repeat(eyes_local[:1], len(bases), 0), atol=1e-9)


# -- 3. link visuals = yourdfpy's forward kinematics of the URDF ------------------------------
@pytest.mark.parametrize("name", SERIAL)
def test_link_visuals_match_urdf(name):
    scene = _scene(name)
    urdf = yourdfpy.URDF.load(str(scene.robot.urdf_path))
    assert list(urdf.actuated_joint_names) == list(scene.robot.joint_names)
    geoms = [go.name for go in scene.geom.geometryObjects]
    visual_links = [link for link, l in urdf.link_map.items() if l.visuals]
    assert sorted(g.rsplit("_", 1)[0] for g in geoms) == sorted(visual_links)
    for q in _states(scene, n=4, seed=2):
        urdf.update_cfg(q)
        frame = scene.frame(q)
        for g in geoms:
            link = g.rsplit("_", 1)[0]
            vis = urdf.link_map[link].visuals[int(g.rsplit("_", 1)[1])]
            T = urdf.get_transform(link) @ (np.eye(4) if vis.origin is None else vis.origin)
            pos, wxyz = frame.poses[f"/robot/{g}"]
            np.testing.assert_allclose(pos, T[:3, 3], atol=1e-9)
            np.testing.assert_allclose(_rot(wxyz), T[:3, :3], atol=1e-9)


# -- 4. platform legs -------------------------------------------------------------------------
def test_platform_legs():
    scene = _scene("platform3")
    pf = scene.platform
    for q in _states(scene, seed=3):
        frame = scene.frame(q)
        R = rotation(q[1], q[2])
        for i in range(3):
            base, top = frame.pivots[i]
            np.testing.assert_allclose(base, pf.b[i], atol=1e-12)
            np.testing.assert_allclose(top, np.array([0.0, 0.0, q[0]]) + R @ pf.p_a[i], atol=1e-12)
        np.testing.assert_allclose(frame.lengths, pf.leg_lengths(q), atol=1e-9)


# -- 5. rotations and colours -----------------------------------------------------------------
def test_quaternion_matches_scipy():
    rng = np.random.default_rng(4)
    rots = list(Rotation.random(200, random_state=5))
    for _ in range(50):                         # near and at a half turn about random axes
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        rots.append(Rotation.from_rotvec(axis * (np.pi - rng.uniform(0, 1e-3))))
        rots.append(Rotation.from_rotvec(axis * np.pi))
    rots += [Rotation.from_rotvec(np.pi * e) for e in np.eye(3)] + [Rotation.identity()]
    for r in rots:
        ours = quaternion(r.as_matrix())
        ref = r.as_quat(scalar_first=True)
        assert np.linalg.norm(ours) == pytest.approx(1.0, abs=1e-12)
        assert min(np.linalg.norm(ours - ref), np.linalg.norm(ours + ref)) < 1e-9
        np.testing.assert_allclose(_rot(ours), r.as_matrix(), atol=1e-9)


def test_z_to():
    rng = np.random.default_rng(6)
    dirs = list(rng.normal(size=(100, 3)) * rng.uniform(0.01, 10, (100, 1)))
    dirs += [np.array([0, 0, -1.0]), np.array([0, 0, -3.0]), np.array([0, 0, 2.0]),
             np.array([1e-4, 0, -1.0]), np.array([0, -1e-5, -2.0])]
    for d in dirs:
        wxyz = z_to(d)
        assert np.linalg.norm(wxyz) == pytest.approx(1.0, abs=1e-12)
        np.testing.assert_allclose(_rot(wxyz) @ [0, 0, 1.0], d / np.linalg.norm(d), atol=1e-9)


def test_pressure_color():
    turbo = colormaps["turbo"]
    ends = [tuple(int(round(255 * c)) for c in turbo(s)[:3]) for s in (0.0, 1.0)]
    lo, hi = 1e5, 2.1e7
    assert pressure_color(lo, lo, hi) == ends[0] and pressure_color(hi, lo, hi) == ends[1]
    assert pressure_color(lo - 5e6, lo, hi) == ends[0] and pressure_color(hi * 3, lo, hi) == ends[1]
    mid = tuple(int(round(255 * c)) for c in turbo(0.5)[:3])
    assert pressure_color(0.5 * (lo + hi), lo, hi) == mid
    assert ends[0][2] > ends[0][0] and ends[1][0] > ends[1][2]     # blue at tank, red at supply


# -- 6. timeline ------------------------------------------------------------------------------
def test_window_and_index_at():
    rng = np.random.default_rng(7)
    t = np.cumsum(rng.uniform(0.001, 0.05, 3000))
    tl = Timeline(["j"], ["a"], t)
    for i in [0, 1, 5, 100, 1499, 2999, *rng.integers(0, 3000, 30)]:
        for seconds, max_points in [(0.0, 10), (0.5, 400), (5.0, 50), (1e3, 7), (2.0, 1)]:
            w = tl.window(int(i), seconds, max_points)
            assert w[-1] == i and 1 <= len(w) <= max_points
            assert np.all(np.diff(w) > 0) and w[0] >= 0
            assert t[i] - t[w[0]] <= seconds
            inside = np.flatnonzero((t >= t[i] - seconds) & (np.arange(len(t)) <= i))
            assert w[0] >= inside[0] and set(w) <= set(inside)
    for s in np.concatenate([rng.uniform(t[0], t[-1], 200), t[::97]]):
        k = tl.index_at(s)
        assert t[k] <= s + 1e-9 and (k == len(t) - 1 or t[k + 1] > s)
    assert tl.index_at(t[0] - 1.0) == 0 and tl.index_at(t[-1] + 1.0) == len(t) - 1


def test_held():
    times = np.arange(8) * 0.01 + 1.0
    key = lambda s: int(round(s * 1e6))
    stamped = {key(times[2]): np.array([1.0, 2.0]), key(times[5]): np.array([3.0, 4.0])}
    out = _held(times, stamped, 2)
    np.testing.assert_array_equal(out, [[1, 2]] * 5 + [[3, 4]] * 3)
    assert np.isnan(_held(times, {}, 3)).all() and _held(times, {}, 3).shape == (8, 3)
    at0 = _held(times, {key(times[0]): np.array([7.0])}, 1)
    np.testing.assert_array_equal(at0, np.full((8, 1), 7.0))


def test_held_value_with_nan():
    """A value with a NaN entry is still the first value (it once raised StopIteration, or was
    back-filled by a later complete value)."""
    times = np.arange(4) * 0.01
    key = lambda s: int(round(s * 1e6))
    later = {key(times[1]): np.array([np.nan, 1.0]), key(times[3]): np.array([2.0, 3.0])}
    np.testing.assert_array_equal(_held(times, later, 2), [[np.nan, 1.0]] * 3 + [[2.0, 3.0]])
    out = _held(times, {key(times[1]): np.array([np.nan, 1.0])}, 2)
    np.testing.assert_array_equal(out, [[np.nan, 1.0]] * 4)


def test_live_timeline():
    live = LiveTimeline(["j1", "j2"], ["a1", "a2", "a3"], capacity=50)
    assert len(live) == 0 and len(live.snapshot()) == 0
    assert live.snapshot().q.shape == (0, 2)
    for k in range(120):
        live.append(0.01 * k, q=np.array([k, -k], float), p_a=np.full(3, float(k)))
        live.append(0.01 * k, q=np.array([1e9, 1e9]))          # same time: ignored
        live.append(0.01 * k - 0.5, q=np.array([1e9, 1e9]))    # earlier: ignored
        assert len(live) == min(k + 1, 50)
    snap = live.snapshot()
    np.testing.assert_allclose(snap.t, 0.01 * np.arange(70, 120))
    assert snap.q.shape == (50, 2) and snap.q_d.shape == (50, 2) and snap.p_a.shape == (50, 3)
    np.testing.assert_array_equal(snap.q[:, 0], np.arange(70, 120))
    assert snap.u.shape == (50, 3) and np.isnan(snap.u).all()
    assert snap.has["q"] and snap.has["p_a"] and not snap.has["u"] and not snap.has["q_d"]
