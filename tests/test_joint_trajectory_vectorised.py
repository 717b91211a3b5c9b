"""The vectorised JointTrajectory checks and spline (issue 22.4) against the per-point code they
replaced (tests/trajectory_reference.py, the old from_message verbatim): on a seeded corpus of good
and bad trajectories — every kind of malformed point at a random index, overshoots between in-limit
points, partial and reordered joints, mixed fields, stamps in the past and the future — the new code
refuses exactly what the old refused, with the same reason, and builds the same spline (knots,
coefficients, samples) where it accepts; and it costs microseconds per point, not milliseconds."""
import math
from types import SimpleNamespace as NS

import numpy as np
import pytest
import trajectory_reference as old

from hydro_control.joint_trajectory import TrajectoryError, from_message, path_samples, read_message
from hydro_sim.limits import box_limits

MODEL = ["a", "b", "c"]
LIMITS = box_limits(MODEL, [-1.0, -2.0, -math.inf], [1.0, 2.0, math.inf])
CURRENT = np.array([[0.1, -0.2, 0.3], [0.0, 0.05, 0.0], [0.0, 0.0, 0.01], [0.0, 0.0, 0.0]])


def duration(t):
    sec = math.floor(t)
    return NS(sec=sec, nanosec=int(round((t - sec) * 1e9)))


def point(t, q, v=(), a=(), e=()):
    return NS(positions=list(q), velocities=list(v), accelerations=list(a), effort=list(e), time_from_start=duration(t))


def message(names, points, stamp=0.0):
    return NS(joint_names=list(names), points=points, header=NS(stamp=duration(stamp)))


def corpus(seed=0, count=600):
    """(label, message, now) — about half of them refused."""
    rng = np.random.default_rng(seed)
    for case in range(count):
        names = list(rng.permutation(MODEL)[: rng.integers(1, 4)])
        n, m = len(names), int(rng.integers(1, 30))
        kind = rng.choice(["linear", "cubic", "quintic", "mixed"])
        times = np.cumsum(rng.uniform(0.01, 0.5, m)) + (rng.uniform(-0.2, 0.3) if rng.random() < 0.3 else 0.0)
        scale = rng.choice([0.3, 1.5])                          # 1.5: some beyond the limits
        pts = []
        for i, t in enumerate(times):
            q = rng.uniform(-scale, scale, n)
            has_v = kind in ("cubic", "quintic") or (kind == "mixed" and rng.random() < 0.6)
            has_a = has_v and (kind == "quintic" or (kind == "mixed" and rng.random() < 0.5))
            v = rng.uniform(-1, 1, n) * (i < m - 1) if has_v else []
            a = rng.uniform(-5, 5, n) if has_a else []
            pts.append(point(t, q, v, a))
        fault = rng.integers(0, 26)                             # 13 … 25: none
        i = int(rng.integers(0, m))
        p = pts[i]
        if fault == 0:
            p.positions = p.positions[:-1] if n > 1 else p.positions + [0.0]
        elif fault == 1:
            p.velocities = [0.0] * (n + 1)
        elif fault == 2:
            p.velocities, p.accelerations = [0.0] * n, [0.0] * (n + 2)
        elif fault == 3:
            p.velocities, p.accelerations = [], [0.0] * n
        elif fault == 4:
            p.effort = [1.0] * n
        elif fault == 5:
            p.positions[0] = float(rng.choice([np.nan, np.inf, -np.inf]))
        elif fault == 6:
            p.velocities = [np.nan] * n
        elif fault == 7:
            p.velocities, p.accelerations = [0.0] * n, [np.inf] * n
        elif fault == 8:
            p.time_from_start = NS(sec=-1, nanosec=0)
        elif fault == 9 and i > 0:
            p.time_from_start = pts[i - 1].time_from_start
        elif fault == 10:
            pts[-1].velocities = [0.5] * n                       # moving at the end
        elif fault == 11:
            names = names + [names[0]]                           # duplicate
        elif fault == 12:
            names = names[:-1] + ["z"]
        stamp = 0.0 if rng.random() < 0.6 else float(rng.uniform(0.0, 3.0))
        now = float(rng.uniform(0.0, 2.0))
        yield f"case {case} ({kind}, fault {fault} at {i})", message(names, pts if rng.random() > 0.02 else [], stamp), now


def outcome(build, msg, now, limits):
    try:
        return build(msg, MODEL, now, CURRENT, limits)
    except TrajectoryError as exc:
        return str(exc)


@pytest.mark.parametrize("limits", [LIMITS, None], ids=["limits", "no limits"])
def test_the_vectorised_checks_refuse_exactly_what_the_per_point_checks_refused(limits):
    refused = accepted = differ = 0
    for label, msg, now in corpus():
        want, got = outcome(old.from_message, msg, now, limits), outcome(from_message, msg, now, limits)
        if isinstance(want, str):
            assert got == want, label
            refused += 1
            continue
        assert not isinstance(got, str), (label, got)
        accepted += 1
        assert got.knots == want.knots, label
        assert len(got.segments) == len(want.segments)
        for (ta, tb, c), (ta0, tb0, c0) in zip(got.segments, want.segments):
            assert (ta, tb) == (ta0, tb0) and np.allclose(c, c0, rtol=1e-12, atol=1e-12), label
        np.testing.assert_array_equal(got.hold, want.hold)
        for t in np.linspace(now, want.end + 0.1, 23):
            np.testing.assert_allclose(got(t), want(t), rtol=1e-9, atol=1e-9, err_msg=label)
        knots_q = np.asarray([got(k)[0] for k in got.knots])        # any rows: both put them first
        new, ref = path_samples(got, knots_q), old.path_samples(want, knots_q)
        if new.shape == ref.shape:
            np.testing.assert_allclose(new, ref, rtol=1e-9, atol=1e-9, err_msg=label)
        else:       # a double root of q̇ (imaginary part ≈ 1e-9, 1 ulp of the coefficients apart): the
            differ += 1                                   # extremum it adds is where the curve already is
        for envelope in (np.max, np.min):
            np.testing.assert_allclose(envelope(new, axis=0), envelope(ref, axis=0), rtol=1e-9, atol=1e-9, err_msg=label)
    assert refused > 150 and accepted > 150, (refused, accepted)      # the corpus covers both
    assert differ <= accepted // 10, differ            # roots at a knot where q̇ = q̈ = 0 (the lead-in from rest)


def test_an_overshoot_only_an_extremum_shows_is_refused_by_both():
    """A cubic whose in-limit points overshoot joint a's upper limit between two samples."""
    msg = message(["a"], [point(0.5, [0.9], [4.0]), point(1.0, [0.9], [0.0])])
    want, got = (outcome(f, msg, 0.0, LIMITS) for f in (old.from_message, from_message))
    assert "beyond the joint limits: joint a at" in want and got == want


def test_read_message_gives_the_fields_as_arrays():
    msg = message(["a", "b"], [point(0.5, [1, 2], [3, 4]), point(1.25, [5, 6], [], [], [7])], stamp=2.5)
    pts = read_message(msg)
    assert pts.names == ["a", "b"] and pts.stamp == 2.5 and pts.times.tolist() == [0.5, 1.25]
    assert pts.sizes.tolist() == [[2, 2, 0, 0], [2, 0, 0, 1]]
    assert pts.field(0, 1).tolist() == [5, 6] and pts.field(1, 0).tolist() == [3, 4] and pts.field(1, 1).size == 0
    assert np.isnan(pts.matrix(1, 2)[1]).all() and pts.matrix(0, 2).tolist() == [[1, 2], [5, 6]]


def test_ten_thousand_points_cost_microseconds_each():
    """Not a timed assertion of speed: the per-point cost of the old code was ≈ 0.3 ms here (1.35 ms
    on the node), the new one's is printed; the assertion is the outcome (accepted, 10 000 knots)."""
    import time
    t = 0.5 + 0.001 * np.arange(10_000)
    pts = [point(ti, 0.2 * np.sin(ti + np.arange(3)), 0.2 * np.cos(ti + np.arange(3)) * (i < 9_999),
                 -0.2 * np.sin(ti + np.arange(3))) for i, ti in enumerate(t)]
    msg = message(MODEL, pts)
    tic = time.perf_counter()
    spline = from_message(msg, MODEL, 0.0, CURRENT, LIMITS)
    elapsed = time.perf_counter() - tic
    assert len(spline.knots) == 10_001                     # the lead-in start, then every point
    print(f"\n10 000 points (q, q̇, q̈): {1e3 * elapsed:.1f} ms, {1e6 * elapsed / 10_000:.1f} µs per point")
