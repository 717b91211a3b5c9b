#!/usr/bin/env python3
"""Plant real-time factor (simulated s per wall s), in-process, one core, 1 kHz output (issues 4, 9).

Each plant runs from rest with a sinusoidal valve command on every actuator (so flows, friction and
pressures are all active); JIT compilation is excluded by a warm-up. Goals: hdhsm7 ≥ 20×, the
platform3 plant (compiled path) ≥ 20×; its numpy path (the reference Platform3) is measured in the
same run beside it.
"""
import statistics
import time

import numpy as np

from hydro_common.paths import read_description
from hydro_dynamics.parallel import Platform3
from hydro_sim.plant import PlatformPlant, load_plant


def rtf(name, seconds, repeats=3, make=None):
    plant = load_plant(name, dt=1e-3) if make is None else make()
    n = len(plant.hyd.specs)
    amp = 0.3 * plant.hyd.input_range
    for k in range(20):
        plant.step(np.zeros(n))
    results = []
    for _ in range(repeats):
        steps = int(seconds / plant.dt)
        start = time.perf_counter()
        for k in range(steps):
            plant.step(amp * np.sin(2 * np.pi * 0.5 * plant.t + np.arange(n)))
        results.append(steps * plant.dt / (time.perf_counter() - start))
    return statistics.median(results), plant.substeps, 1e6 * plant.dt / statistics.median(results)


def platform_numpy():
    """platform3 on the numpy reference dynamics (PlatformPlant(fast=False)), as load_plant builds it."""
    path, desc = read_description("platform3")
    return PlatformPlant(Platform3(desc, desc.get("name", path.stem)), dt=1e-3, fast=False)


def machine_cost(name, seconds=1.0, repeats=3):
    """µs per step of the bare plant and of the same plant behind its 'rig' sensors (hydro_sim.sensors
    .Machine: readings, noise, delays, valve electronics), measured alternately in one run."""
    from hydro_sim.sensors import Machine
    bare, rig = load_plant(name, dt=1e-3), Machine(load_plant(name, dt=1e-3), "rig", seed=1)
    n = len(bare.hyd.specs)
    amp = 0.3 * bare.hyd.input_range
    times = {"bare": [], "rig": []}
    for _ in range(repeats):
        for label, obj in (("bare", bare), ("rig", rig)):
            plant = getattr(obj, "plant", obj)
            steps = int(seconds / plant.dt)
            start = time.perf_counter()
            for k in range(steps):
                if label == "rig":
                    obj.measure()
                    obj.set_valves(amp * np.sin(2 * np.pi * 0.5 * plant.t + np.arange(n)))
                    obj.step()
                else:
                    obj.outputs()
                    obj.step(amp * np.sin(2 * np.pi * 0.5 * plant.t + np.arange(n)))
            times[label].append(1e6 * (time.perf_counter() - start) / steps)
    return statistics.median(times["bare"]), statistics.median(times["rig"])


def main():
    print("\n## Plant real-time factor (1 kHz output, RK4 sub-steps, median of 3)\n")
    print("| plant | sub-steps per 1 ms | µs per 1 ms step | real-time factor |")
    print("|---|---:|---:|---:|")
    for label, name, seconds, make in (("hdhsm7", "hdhsm7", 2.0, None), ("pbvs_arm5", "pbvs_arm5", 2.0, None),
                                       ("hydroid_bench", "hydroid_bench", 2.0, None),
                                       ("platform3 (compiled)", "platform3", 2.0, None),
                                       ("platform3 (numpy reference)", "platform3", 0.1, platform_numpy)):
        factor, sub, us = rtf(name, seconds, make=make)
        print(f"| {label} | {sub} | {us:.0f} | {factor:.2f}× |")
    print("\n## The realistic rig's cost: plant + outputs vs the machine behind its 'rig' sensors (µs per step)\n")
    print("| plant | bare | rig | ratio |")
    print("|---|---:|---:|---:|")
    for name in ("hdhsm7", "platform3", "hydroid_bench"):
        bare, rig = machine_cost(name)
        print(f"| {name} | {bare:.0f} | {rig:.0f} | {rig / bare:.2f} |")


if __name__ == "__main__":
    main()
