"""``hydro run PKG EXECUTABLE`` — what ``ros2 run`` does: find <prefix>/lib/<pkg>/<exe> through
the ament index (AMENT_PREFIX_PATH) and execute it with the remaining arguments."""
from __future__ import annotations

import os
import sys
from pathlib import Path


def prefixes() -> list[Path]:
    paths = [Path(p) for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    if Path(sys.prefix) not in paths:
        paths.append(Path(sys.prefix))
    return paths


def find_executable(package: str, executable: str) -> Path:
    known = []
    for prefix in prefixes():
        if not (prefix / "share" / "ament_index" / "resource_index" / "packages" / package).exists():
            continue
        lib = prefix / "lib" / package
        candidate = lib / executable
        if candidate.is_file() and os.access(candidate, os.X_OK):
            return candidate
        if lib.is_dir():
            known += sorted(p.name for p in lib.iterdir() if os.access(p, os.X_OK))
        break
    else:
        raise FileNotFoundError(f"package '{package}' not found in the ament index "
                                f"(AMENT_PREFIX_PATH={os.environ.get('AMENT_PREFIX_PATH', '')!r})")
    raise FileNotFoundError(f"no executable '{executable}' in package '{package}' "
                            f"(found: {', '.join(known) or 'none'})")


def executables() -> dict[str, list[str]]:
    """Every package of the ament index with its executables, as ``ros2 pkg executables`` finds them:
    a package is the first prefix whose resource index has it; its executables are the executable
    files under <prefix>/lib/<pkg> (sub-folders walked, hidden ones skipped), by relative path."""
    found: dict[str, list[str]] = {}
    for prefix in prefixes():
        index = prefix / "share" / "ament_index" / "resource_index" / "packages"
        if not index.is_dir():
            continue
        for marker in sorted(index.iterdir()):
            if marker.name in found:
                continue                    # an earlier prefix has it (AMENT_PREFIX_PATH's order)
            lib = prefix / "lib" / marker.name
            exes = []
            for dirpath, dirnames, filenames in os.walk(lib):
                dirnames[:] = sorted(d for d in dirnames if not d.startswith("."))
                exes += [str((Path(dirpath) / f).relative_to(lib)) for f in sorted(filenames)
                         if os.access(Path(dirpath) / f, os.X_OK)]
            found[marker.name] = exes
    return {name: exes for name, exes in sorted(found.items()) if exes}


def executables_text() -> str:
    """The packages and executables as ``hydro run --help`` lists them (one ``PACKAGE EXECUTABLE`` a
    line, as ``ros2 pkg executables`` prints them)."""
    listing = executables()
    where = os.pathsep.join(str(p) for p in prefixes())
    lines = [f"executables (PACKAGE EXECUTABLE, from the ament index of {where}; as ros2 pkg executables):"]
    lines += [f"  {package} {exe}" for package, exes in listing.items() for exe in exes]
    return "\n".join(lines if listing else lines + ["  none found"])


def cmd_run(args) -> int:
    try:
        exe = find_executable(args.package, args.executable)
    except FileNotFoundError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    os.execv(str(exe), [str(exe), *args.args])
    return 0    # not reached
