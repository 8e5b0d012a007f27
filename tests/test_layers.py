"""The package's floors: data flows one way (core -> sim -> data -> policy -> env -> benchmark -> pipeline -> CLIs),
so no module imports a subpackage of a floor above its own."""

import ast
from pathlib import Path

import lerobot_orpa

FLOORS = [
    {"errors", "core", "shard", "parallel", "configs"},
    {"sim", "kinematics", "devices", "language"},
    {"data", "envs", "robots", "teleoperators", "policies"},
    {"session", "benchmark"},
    {"merge", "pipeline"},
    {"scripts"},
]
FLOOR = {name: i for i, names in enumerate(FLOORS) for name in names}
PACKAGE = Path(lerobot_orpa.__file__).parent


def imported_subpackages(path: Path) -> set[str]:
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            modules = [node.module] + [f"{node.module}.{a.name}" for a in node.names]
        elif isinstance(node, ast.Import):
            modules = [a.name for a in node.names]
        else:
            continue
        names |= {m.split(".")[1] for m in modules if m.startswith("lerobot_orpa.") and m.count(".") >= 1}
    return names - {""}


def test_every_subpackage_has_a_floor():
    found = {p.stem if p.is_file() else p.name for p in PACKAGE.iterdir() if not p.name.startswith(("_", "."))}
    assert found == set(FLOOR)


def test_no_module_imports_a_floor_above_its_own():
    upward = []
    for path in sorted(PACKAGE.rglob("*.py")):
        relative = path.relative_to(PACKAGE)
        if relative.name == "__init__.py" and len(relative.parts) == 1:
            continue
        own = FLOOR[relative.parts[0].removesuffix(".py")]
        upward += [f"{relative} imports {name}" for name in imported_subpackages(path) if FLOOR[name] > own]
    assert upward == []
