"""µs per controller update on platform3: velocity, computed force, and computed force + MCCPM
(issue 11 target: ≤ 50 µs for computed force + MCCPM), plus the in-process feedforward helper
(PlatformFeedforward: compiled inverse dynamics), printed as a markdown table."""
import time

import numpy as np

from hydro_control.base import Measurement
from hydro_control.calibration import calibrate
from hydro_control.computed_force import PlatformFeedforward
from hydro_control.registry import make_controller
from hydro_dynamics.parallel import platform_trajectory
from hydro_sim.plant import load_plant

N = 5000


def main():
    model = load_plant("platform3")
    cal = calibrate(model)
    plant = load_plant("platform3")
    m = Measurement.from_plant(plant)
    ts = np.linspace(0.0, 2.0, N)
    q, qd, qdd, _ = platform_trajectory("T1", ts)
    refs = [np.vstack([q[k], qd[k], qdd[k]]) for k in range(N)]
    ff = PlatformFeedforward(model)
    ffs = [ff(r) for r in refs]
    rows = []
    t0 = time.perf_counter()
    for r in refs:
        ff(r)
    rows.append(("feedforward (PlatformFeedforward)", (time.perf_counter() - t0) / N * 1e6))
    for name in ("velocity", "computed_force", "velocity+mccpm", "computed_force+mccpm"):
        c = make_controller(name, model, dt=0.01, calibration=cal)
        for k in range(200):
            c.update(m, refs[k], ffs[k])
        best = float("inf")
        for _ in range(3):
            c.reset()
            t0 = time.perf_counter()
            for k in range(N):
                c.update(m, refs[k], ffs[k])
            best = min(best, (time.perf_counter() - t0) / N * 1e6)
        rows.append((f"{name} update", best))
    print("| platform3 controller step | µs per call (best of 3 × %d) |" % N)
    print("|---|---|")
    for name, us in rows:
        flag = " (target ≤ 50)" if name.startswith("computed_force+mccpm") else ""
        print(f"| {name} | {us:.1f}{flag} |")


if __name__ == "__main__":
    main()
