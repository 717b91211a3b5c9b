#!/usr/bin/env python3
"""Regenerate config/robots/<name>.urdf from config/robots/<name>.yaml (all robots if none named).

Usage: python tools/gen_urdf.py [NAME ...] [--check]
--check exits 1 if a committed URDF differs from what its YAML generates.
"""
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT / "src" / pkg) for pkg in ("hydro_common", "hydro_dynamics")]
from hydro_common.paths import read_description  # noqa: E402
from hydro_dynamics.urdf_gen import ModelError, generate_urdf  # noqa: E402


def main(argv):
    check = "--check" in argv
    names = [a for a in argv if not a.startswith("--")]
    robots = ROOT / "config" / "robots"
    yamls = [robots / f"{n}.yaml" for n in names] or sorted(robots.glob("*.yaml"))
    stale = []
    for path in yamls:
        try:
            _, desc = read_description(str(path))      # validated against its schema
            if "kinematics" not in desc:
                continue
            text = generate_urdf(desc)
        except (ModelError, ValueError) as exc:
            print(f"error: {path.name}: {exc}", file=sys.stderr)
            return 2
        out = robots / desc["urdf"]
        if check:
            if not out.exists() or out.read_text() != text:
                stale.append(out.name)
            continue
        out.write_text(text)
        print(f"wrote {out.relative_to(ROOT)}")
    if stale:
        print("stale URDF (run tools/gen_urdf.py): " + ", ".join(stale), file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
