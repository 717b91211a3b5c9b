"""No false positive (issue 22.2): the normal seed runs — hdhsm7 with its 3 t load on the seed-000
drives under each of its three controllers, and the thesis' platform runs closest to a bound (T1
and T4 on platform3's own valves, which cannot follow them: the valves saturate most of the time
and the tracking error reaches 75 mm) — run under the supervisor's defaults (the runner's, on by
default, as the controller node's) and never trip. Each rule's margin, the largest value a run
reached as a fraction of its bound, is asserted below the value measured here plus a little, so
a change that eats into it is seen. Measured over all 64 thesis-table45 runs, the six hdhsm-tracking
closed loops (ideal and the `typical`/`rig` machine): docs/DESIGN.md "The motion supervisor"."""
import numpy as np
import pytest

import hydro_control.runner as runner
from hydro_control.calibration import calibrate
from hydro_control.experiments import hdhsm_tracking as H
from hydro_control.experiments import thesis_table45 as X

pytestmark = [pytest.mark.slow, pytest.mark.timeout(900)]


@pytest.fixture
def supervisors(monkeypatch):
    """Every supervisor the runner makes, in order."""
    made, build = [], runner.supervised

    def spy(supervisor, controller, model):
        made.append(build(supervisor, controller, model))
        return made[-1]
    monkeypatch.setattr(runner, "supervised", spy)
    return made


def peaks(made):
    assert made and all(sv is not None for sv in made)
    assert [sv.trip for sv in made] == [None] * len(made) and sum(sv.trips for sv in made) == 0
    return {rule: max(float(sv.margins()[rule].max()) for sv in made) for rule in made[0].margins()}


def test_the_hdhsm7_seed000_runs_never_trip(supervisors):
    duration = float(H.load_robot(H.ROBOT).description["drives"][H.DRIVES]["duration"])
    for name in H.CONTROLLERS:
        H.closed_loop_run(name, duration)
    got = peaks(supervisors)
    # measured: tracking 0.50 (backstepping, D1), saturation 0.49 (backstepping: D7 at its limit
    # for 2.15 s of 4.37), pressure 0.42 (pid_position: D2 at 0.98 × 250 bar for 0.42 s of 1), stop 0
    assert got["tracking"] < 0.6 and got["saturation"] < 0.6 and got["pressure"] < 0.5 and got["stop"] < 0.5, got


@pytest.mark.parametrize("trajectory, every, strategy", [
    ("T1", 10, "velocity+mccpm"),            # the largest tracking margin of the 64 runs
    ("T4", 10, "computed_force+mccpm"),
    ("T2", 1, "computed_force"),             # the scenario's run: far from every bound
])
def test_the_thesis_runs_nearest_a_bound_never_trip(supervisors, trajectory, every, strategy):
    model = X.make_model("platform3")
    X.run_one(strategy, trajectory, every, X.DURATION, "platform3", None, calibrate(model), model)
    got = peaks(supervisors)
    limit = {"T1": 0.8, "T4": 0.75, "T2": 0.05}[trajectory]        # measured 0.747, 0.682, 0.004
    # saturation measured 0.22 (T1, T4: 0.85 s at the limit of 3.81)
    assert got["tracking"] < limit and got["saturation"] < 0.3 and got["pressure"] < 0.1 and got["stop"] < 0.1, got
    assert np.isfinite(list(got.values())).all()
