#!/usr/bin/env python3
"""Backstepping ARC: µs per controller update (issue 11 goal: ≤ 150 µs on 7 joints, hdhsm7).

The controller runs closed loop on the plant (so the states are realistic) on the seed-000 drives
(hdhsm7) and on sines (pbvs_arm5); only ``update`` is timed (median over the steps of 3 repeats),
after a warm-up that compiles the numba kernels.
"""
import statistics
import time

import numpy as np

from hydro_control.backstepping import BacksteppingController
from hydro_control.base import Measurement
from hydro_control.registry import load_gains
from hydro_sim.plant import load_plant


def reference_for(plant):
    if plant.robot.name == "hdhsm7":
        from hydro_control.experiments.hdhsm_tracking import drive_reference
        return lambda t: drive_reference(plant.robot, t)
    amp, w = 0.2 * np.ones(plant.robot.nq) * np.array([1, 1, -1, 1, 1])[:plant.robot.nq], 2.0
    return lambda t: np.array([amp * (1 - np.cos(w * t)), amp * w * np.sin(w * t), amp * w ** 2 * np.cos(w * t),
                               -amp * w ** 3 * np.sin(w * t)])


def time_updates(name, steps=1000, repeats=3):
    samples = []
    for _ in range(repeats):
        plant = load_plant(name, dt=1e-3)
        ctrl = BacksteppingController(plant, load_gains("backstepping", robot=name), dt=1e-3)
        ref = reference_for(plant)
        for k in range(steps):
            m = Measurement.from_plant(plant)
            r = ref(plant.t)
            start = time.perf_counter()
            v = ctrl.update(m, r)
            samples.append(time.perf_counter() - start)
            plant.step(v)
    return 1e6 * statistics.median(samples), 1e6 * float(np.percentile(samples, 95)), plant.n_act


def main():
    time_updates("pbvs_arm5", steps=20, repeats=1)          # warm-up (numba compile / cache load)
    print("\n## Backstepping ARC: controller update (median of 3 × 1000 closed-loop steps)\n")
    print("| robot | actuators | µs per update (median) | 95th percentile | goal |")
    print("|---|---:|---:|---:|---|")
    for name, goal in (("hdhsm7", "≤ 150 µs"), ("pbvs_arm5", "—")):
        med, p95, n = time_updates(name)
        print(f"| {name} | {n} | {med:.0f} | {p95:.0f} | {goal} |")


if __name__ == "__main__":
    main()
