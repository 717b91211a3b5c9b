#!/usr/bin/env python3
"""Regenerate a robot's URDF from its YAML (all of config/robots if none named).

Usage: python tools/gen_urdf.py [NAME | PATH/TO/ROBOT.yaml ...] [--check]
A NAME is config/robots/NAME.yaml; a path may be anywhere, and its URDF is written where its
``urdf`` key says, relative to the YAML's folder. A URDF that another YAML in that folder generates
(a copied YAML still naming the original's URDF) is not overwritten. The loader
(hydro_dynamics.robot.robot_urdf) generates the same text at load and refuses a URDF that disagrees.
--check exits 1 if a URDF differs from what its YAML generates.
"""
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT / "src" / pkg) for pkg in ("hydro_common", "hydro_dynamics")]
from hydro_common.paths import read_description  # noqa: E402
from hydro_dynamics.urdf_gen import ModelError, generate_urdf, urdf_owners  # noqa: E402


def _shown(path: Path) -> str:
    try:
        return str(path.resolve().relative_to(ROOT))
    except ValueError:
        return str(path)


def main(argv):
    check = "--check" in argv
    names = [a for a in argv if not a.startswith("--")]
    robots = ROOT / "config" / "robots"
    yamls = [Path(n) if n.endswith((".yaml", ".yml")) else robots / f"{n}.yaml" for n in names]
    stale = []
    for path in yamls or sorted(robots.glob("*.yaml")):
        try:
            _, desc = read_description(str(path))      # validated against its schema
            if "kinematics" not in desc:
                continue
            text = generate_urdf(desc)
        except (ModelError, ValueError) as exc:
            print(f"error: {path.name}: {exc}", file=sys.stderr)
            return 2
        out = path.parent / desc["urdf"]
        current = out.read_text() if out.is_file() else None
        if check:
            if current != text:
                stale.append(out.name)
            continue
        if current == text:
            continue
        owners = [p for p in urdf_owners(out, current) if p.resolve() != path.resolve()] if current else []
        if owners:
            print(f"error: {path.name}: {out.name} is {owners[0].name}'s URDF; give {path.name} its own "
                  f"'urdf' file name", file=sys.stderr)
            return 2
        out.write_text(text)
        print(f"wrote {_shown(out)}")
    if stale:
        print("stale URDF (run tools/gen_urdf.py): " + ", ".join(stale), file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
