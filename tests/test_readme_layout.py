"""The README's layout block names what the tree holds, and holds nothing the tree does not.

The block is the fenced code block right after the marker line ``<!-- layout: ... -->`` in
README.md. Each entry starts at column 0 with a path (``src/hydro_sim/``, ``config/robots/``,
``src/hydro_*/``), followed by its description, which may continue on indented lines. In a
package's entry ``nodes: a, b`` names its node executables and ``experiments: x, y`` its
experiments.

Checked against the tree, independently of the README:
- every ament package in src/ (a directory with a package.xml) has its entry;
- every console script of a package (parsed from its setup.py) and every ``*_node.py`` module with
  a ``main`` is named in that package's entry;
- every experiment ``hydro experiment`` lists (the ``available()`` registry of each package's
  ``experiments`` subpackage) is named in the entry of the package that holds it;
- every folder in config/ has its entry;
and the other way round: every path named exists, every ``nodes:`` / ``experiments:`` item is one
of that package's, every ``*_node`` word in the block is a real node.
"""
import ast
import importlib
import re
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
MARKER = "<!-- layout:"


def layout_block(text: str) -> str:
    """The first fenced code block after the marker line."""
    start = text.find(MARKER)
    assert start >= 0, f"README.md has no line starting with {MARKER!r} before its layout block"
    fence = re.compile(r"^```[^\n]*\n(.*?)^```", re.S | re.M)
    match = fence.search(text, start)
    assert match, "no fenced code block after the layout marker in README.md"
    return match.group(1)


def entries(block: str) -> dict[str, str]:
    """path → description (continuation lines joined)."""
    out: dict[str, str] = {}
    current = None
    for line in block.splitlines():
        if not line.strip():
            continue
        if not line[0].isspace():
            path, _, rest = line.partition(" ")
            assert path not in out, f"README layout names {path} twice"
            current = path
            out[path] = rest.strip()
        else:
            assert current is not None, f"README layout: continuation line before any entry: {line!r}"
            out[current] += " " + line.strip()
    return out


def named(word: str, text: str) -> bool:
    return re.search(rf"(?<![\w-]){re.escape(word)}(?![\w-])", text) is not None


def listed(key: str, text: str) -> list[str]:
    """The items of ``key: a, b, c`` in an entry (up to a ';' or the end)."""
    m = re.search(rf"(?<![\w-]){key}:\s*([^;]*)", text)
    if not m:
        return []
    return [item.strip(" `.") for item in m.group(1).split(",") if item.strip(" `.")]


def packages() -> list[str]:
    return sorted(p.parent.name for p in (REPO / "src").glob("*/package.xml"))


def console_scripts(package: str) -> set[str]:
    """The executables a package's setup.py declares (its ``scripts={...}`` dict), parsed, not
    imported: what a fresh install would put into lib/<package>/."""
    tree = ast.parse((REPO / "src" / package / "setup.py").read_text())
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.keyword) and node.arg == "scripts" and isinstance(node.value, ast.Dict):
            found |= {ast.literal_eval(k) for k in node.value.keys}
    return found


def node_modules(package: str) -> set[str]:
    """``*_node.py`` modules with a top-level ``main`` (a node's entry point; a library module
    named so, such as an rclpy binding, is not a node)."""
    found = set()
    for path in (REPO / "src" / package / package).glob("*_node.py"):
        tree = ast.parse(path.read_text())
        if any(isinstance(f, ast.FunctionDef) and f.name == "main" for f in tree.body):
            found.add(path.stem)
    return found


def experiments(package: str) -> set[str]:
    """What ``hydro experiment`` lists from this package (its ``experiments.available()``)."""
    if not (REPO / "src" / package / package / "experiments" / "__init__.py").is_file():
        return set()
    return set(importlib.import_module(f"{package}.experiments").available())


@pytest.fixture
def layout():
    """The README's layout entries; a missing marker or block fails the test (not a fixture error)."""
    try:
        return entries(layout_block((REPO / "README.md").read_text()))
    except AssertionError as exc:
        pytest.fail(str(exc), pytrace=False)


def test_the_layout_block_is_found_and_parsed():
    block = "ros2_ws/  a\nsrc/x/    b\n          c, nodes: n1, n2; more\n"
    e = entries(block)
    assert e == {"ros2_ws/": "a", "src/x/": "b c, nodes: n1, n2; more"}
    assert listed("nodes", e["src/x/"]) == ["n1", "n2"]
    assert layout_block(f"x\n{MARKER} -->\n\n```\n{block}```\n") == block


def test_every_package_node_and_experiment_is_named(layout):
    missing = []
    for pkg in packages():
        entry = layout.get(f"src/{pkg}/")
        if entry is None:
            missing.append(f"package src/{pkg}/")
            continue
        for exe in sorted(console_scripts(pkg) | node_modules(pkg)):
            if not named(exe, entry):
                missing.append(f"{exe} (in the src/{pkg}/ entry)")
        for name in sorted(experiments(pkg)):
            if name not in listed("experiments", entry):
                missing.append(f"experiment {name} (in the src/{pkg}/ entry's experiments: list)")
    assert not missing, "README.md layout lacks: " + ", ".join(missing)


def test_every_config_folder_is_named(layout):
    folders = sorted(p.name for p in (REPO / "config").iterdir() if p.is_dir())
    assert folders, "no folders in config/"
    missing = [f"config/{f}/" for f in folders if f"config/{f}/" not in layout]
    assert not missing, "README.md layout lacks: " + ", ".join(missing)


def test_nothing_named_is_missing_from_the_tree(layout):
    absent = [path for path in layout if not list(REPO.glob(path.rstrip("/")))]
    all_scripts = set()
    for pkg in packages():
        all_scripts |= console_scripts(pkg) | node_modules(pkg)
    for path, text in layout.items():
        m = re.fullmatch(r"src/(\w+)/", path)
        pkg = m.group(1) if m else None
        nodes = console_scripts(pkg) | node_modules(pkg) if pkg in packages() else set()
        absent += [f"node {n} (src/{pkg}/)" for n in listed("nodes", text) if n not in nodes]
        known = experiments(pkg) if pkg in packages() else set()
        absent += [f"experiment {x} (src/{pkg}/)" for x in listed("experiments", text) if x not in known]
        absent += [f"node {w} ({path})" for w in re.findall(r"(?<![\w-])(\w+_node)(?![\w-])", text)
                   if w not in all_scripts]
    assert not absent, "README.md layout names what the tree does not hold: " + ", ".join(absent)
