"""hydro_sim.limits' platform check over all poses at once (issue 22.4: a 10 000-point platform3
trajectory is 190 000 path samples) refuses exactly what the pose-by-pose loop it replaced refused,
with the same reason, on a seeded corpus of pose sets — all inside, one or more outside at random
rows, and poses whose leg is 1e-13 m inside or outside a bound's tolerance of 1e-12 m — and its batch leg
lengths equal the platform's own leg_lengths to rounding."""
import numpy as np
import pytest

from hydro_sim.limits import leg_lengths, plant_limits
from hydro_sim.model import load_model


@pytest.fixture(scope="module")
def plant():
    return load_model("platform3")


def loop_limits(platform):
    """The check before: hydro_sim/limits.py's legs() as it was, verbatim."""
    lo, hi = platform.min_length, platform.max_length

    def legs(q):
        for pose in np.atleast_2d(q):
            length = platform.leg_lengths(pose, check=False)
            bad = (length < lo - 1e-12) | (length > hi + 1e-12)
            if np.any(bad):
                i = int(np.argmax(bad))
                return (f"pose (z, α, β) = {np.round(pose, 6).tolist()} needs leg {i + 1} at "
                        f"{length[i]:.4f} m, outside [{lo}, {hi}] m")
        return None
    return legs


def on_bound(platform, pose, target, leg):
    """pose with z moved until leg `leg` is `target` m long (to rounding), by bisection."""
    lo_z, hi_z = pose[0] - 0.5, pose[0] + 0.5
    f = lambda z: platform.leg_lengths([z, pose[1], pose[2]], check=False)[leg] - target  # noqa: E731
    for _ in range(200):
        mid = 0.5 * (lo_z + hi_z)
        if (f(mid) > 0) == (f(hi_z) > 0):
            hi_z = mid
        else:
            lo_z = mid
    return np.array([hi_z, pose[1], pose[2]])


def corpus(platform, seed=0):
    rng = np.random.default_rng(seed)
    centre = np.array([0.6, 0.0, 0.0])
    for case in range(300):
        m = int(rng.integers(1, 60))
        spread = rng.choice([0.02, 0.08, 0.3])                     # 0.3: many poses outside
        poses = centre + rng.normal(size=(m, 3)) * [spread, spread, spread]
        if case % 3 == 0:                      # a leg 1e-13 m inside or outside a bound's tolerance
            k = int(rng.integers(0, m))
            target = (platform.max_length + 1e-12 if rng.random() < 0.5 else platform.min_length - 1e-12) \
                + rng.choice([-1e-13, 1e-13])
            poses[k] = on_bound(platform, centre + rng.normal(size=3) * [0.0, 0.005, 0.005], target,
                                int(rng.integers(0, 3)))
            yield poses, poses[k]
        else:
            yield poses, None


def test_the_vectorised_check_refuses_what_the_loop_refused(plant):
    new, old = plant_limits(plant), loop_limits(plant.platform)
    outcomes = {"accepted": 0, "refused": 0, "on a bound, in": 0, "on a bound, out": 0}
    for poses, edge in corpus(plant.platform):
        assert new(poses) == old(poses)
        outcomes["refused" if old(poses) else "accepted"] += 1
        assert new(poses[0]) == old(poses[0])                     # one pose, not a batch
        if edge is not None:
            assert new(edge) == old(edge)
            outcomes["on a bound, out" if old(edge) else "on a bound, in"] += 1
    assert min(outcomes.values()) >= 10, outcomes                 # every kind, many of each


def test_batch_leg_lengths_equal_the_platforms(plant):
    platform = plant.platform
    rng = np.random.default_rng(1)
    poses = np.array([0.6, 0.0, 0.0]) + rng.normal(size=(500, 3)) * 0.2
    want = np.array([platform.leg_lengths(p, check=False) for p in poses])
    assert np.allclose(leg_lengths(platform, poses), want, rtol=0, atol=1e-14)
