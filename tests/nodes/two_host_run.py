"""Test-only (tests/test_two_hosts.py): one short thesis-table45 run over DDS with the plant started
through a command prefix (another network namespace) and the trajectory, feedforward, controller
and recorder here; writes the run's log arrays (npz) and metrics (json) to --out."""
import argparse
import functools
import json
import shlex
import sys
from pathlib import Path

import numpy as np

from hydro_bringup.transport import run_dds
from hydro_control.calibration import calibrate
from hydro_control.experiments import thesis_table45 as X


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--plant-prefix", required=True, help="command prefix of the plant, e.g. 'ip netns exec A'")
    parser.add_argument("--out", required=True)
    parser.add_argument("--strategy", default="computed_force")
    parser.add_argument("--trajectory", default="T1")
    parser.add_argument("--every", type=int, default=10)
    parser.add_argument("--duration", type=float, default=0.3)
    args = parser.parse_args()
    out = Path(args.out)
    model = X.make_plant("platform3")
    transport = functools.partial(run_dds, hosts={"plant": shlex.split(args.plant_prefix)}, log_dir=out / "logs")
    transport.name = "dds"
    metrics, log = X.run_one(args.strategy, args.trajectory, args.every, args.duration, "platform3", None,
                             calibrate(model), model, transport=transport)
    np.savez(out / "log.npz", **log)
    (out / "metrics.json").write_text(json.dumps(metrics, default=float))
    return 0


if __name__ == "__main__":
    sys.exit(main())
