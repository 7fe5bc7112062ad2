"""The house rules of docs/architecture.md, checked on the source: which room may import which.

Every ``import`` and ``from ... import`` in prefex_cli (at any depth, TYPE_CHECKING blocks
included) is resolved to a prefex room, and each room may import only the rooms below it.
"""

from __future__ import annotations

import ast
from collections.abc import Iterator
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "prefex_cli"

#: room -> the rooms it may import (itself always allowed). A room is a top-level module or
#: package of prefex_cli.
GROUND = {
    "errors",
    "answers",
    "clock",
    "yaml_section",
    "records",
    "failpoints",
    "files",
    "printable",
}
LEARNING = GROUND | {"learning"}
DOMAIN = LEARNING | {"profiles", "power", "batch", "batch_export", "protocol"}
ALLOWED: dict[str, set[str]] = {
    **{room: GROUND for room in GROUND},
    "learning": GROUND,
    **{room: DOMAIN for room in ("profiles", "power", "batch", "batch_export", "protocol")},
    "exo": GROUND | {"profiles"},  # a DeviceSpec, never the protocol (session builds it)
    "participants": DOMAIN - {"learning"},
    "log": DOMAIN - {"learning"},
    "lsl": DOMAIN | {"log"},
    "live": DOMAIN | {"log"},
    "session": DOMAIN | {"exo", "participants", "log", "lsl", "live"},
    "report": GROUND,  # records.features: the features' colors
    "simulate": DOMAIN | {"participants"},
    "sweep": DOMAIN | {"participants", "simulate", "report"},
    "demo": DOMAIN | {"session", "log", "participants", "exo"},
    "analysis": DOMAIN | {"log", "lsl", "report"},  # lsl/layout.py: prefex's LSL stream names
    "cli": set(),  # anything
    "__main__": {"cli"},
    "__init__": set(),
}
TERMINAL = ("typer", "rich", "click")
#: (room, room below it) -> the only modules of the room below that the room may import.
#: learning/ shares the ground's vocabulary (records/features.py: the feature names, the order
#: of the learner's six columns) but not the session file's records: the session builds the
#: file's LearningRecord from the learner's own LearnerSnapshot (session/learning_record.py).
ONLY: dict[tuple[str, str], tuple[str, ...]] = {
    ("learning", "records"): ("prefex_cli.records.features",),
}


def _imports(path: Path) -> Iterator[tuple[int, str]]:
    """(line, absolute module) of every import in ``path``."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    package = parts[:-1]
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield node.lineno, alias.name
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[: len(package) - node.level + 1] if node.level > 1 else package
                if parts[-1] == "__init__" and node.level == 1:
                    base = parts[:-1]
                module = ".".join((*base, node.module) if node.module else base)
            else:
                module = node.module or ""
            yield node.lineno, module
            for alias in node.names:  # "from . import x" imports the module x
                yield node.lineno, f"{module}.{alias.name}"


def _room(path: Path) -> str:
    return path.relative_to(PACKAGE).parts[0].removesuffix(".py")


def _violations() -> list[str]:
    found = []
    for path in sorted(PACKAGE.rglob("*.py")):
        room = _room(path)
        allowed = ALLOWED.get(room)
        where = path.relative_to(PACKAGE.parent)
        if allowed is None:
            found.append(f"{where}: room {room!r} is not in the architecture (add it)")
            continue
        for line, module in _imports(path):
            top = module.split(".")[0]
            if top in TERMINAL and room != "cli":
                found.append(f"{where}:{line}: imports {module} (only cli/ may)")
            if top != "prefex_cli" or "." not in module:
                continue
            target = module.split(".")[1]
            if (PACKAGE / target).is_dir() or (PACKAGE / f"{target}.py").exists():
                if room == "cli" or target in (room, "__version__"):
                    continue
                if target not in allowed:
                    found.append(f"{where}:{line}: {room} imports {module}")
                only = ONLY.get((room, target))
                if only is not None and not any(
                    module == name or module.startswith(name + ".") for name in only
                ):
                    found.append(f"{where}:{line}: {room} imports {module} (only {only})")
    return found


def test_every_room_imports_only_the_rooms_below_it() -> None:
    assert _violations() == []


@pytest.mark.parametrize(
    "room, forbidden",
    [
        ("exo", "session"),
        ("exo", "protocol"),
        ("learning", "exo"),
        ("learning", "log"),
        ("learning", "session"),
        ("learning", "analysis"),
        ("analysis", "exo"),
        ("records", "profiles"),
        ("sweep", "analysis"),
        ("report", "analysis"),
        ("report", "sweep"),
    ],
)
def test_the_issue_rules_are_among_them(room: str, forbidden: str) -> None:
    assert forbidden not in ALLOWED[room]


def test_the_learner_does_not_build_the_file_format() -> None:
    assert ONLY[("learning", "records")] == ("prefex_cli.records.features",)


def test_the_checker_sees_an_import_outside_the_only_modules() -> None:
    fake = PACKAGE / "learning" / "_probe_violation.py"
    fake.write_text("from ..records.session import LearningRecord\n", encoding="utf-8")
    try:
        found = _violations()
    finally:
        fake.unlink()
    assert (
        "prefex_cli/learning/_probe_violation.py:1: learning imports prefex_cli.records.session"
        " (only ('prefex_cli.records.features',))"
    ) in found


def _shared_basenames(paths: list[Path]) -> dict[str, list[str]]:
    """Module file names held by more than one module (``__init__``/``__main__`` aside)."""
    where: dict[str, list[str]] = {}
    for path in paths:
        if path.name not in ("__init__.py", "__main__.py"):
            where.setdefault(path.name, []).append(path.relative_to(PACKAGE).as_posix())
    return {name: sorted(found) for name, found in sorted(where.items()) if len(found) > 1}


def test_no_two_modules_share_a_file_name() -> None:
    """A file's name says what it holds, also out of its folder (a traceback, an editor tab)."""
    assert _shared_basenames(sorted(PACKAGE.rglob("*.py"))) == {}


def test_the_name_check_sees_a_repeated_name() -> None:
    paths = [PACKAGE / "a" / "summary.py", PACKAGE / "b" / "summary.py", PACKAGE / "a" / "x.py"]
    paths += [PACKAGE / "a" / "__init__.py", PACKAGE / "b" / "__init__.py"]
    assert _shared_basenames(paths) == {"summary.py": ["a/summary.py", "b/summary.py"]}


def test_the_checker_sees_a_violation(tmp_path: Path) -> None:
    """The rule check itself can fail: a relative import from exo into session is caught."""
    source = "from ...session.clock import Clock\nimport rich\n"
    tree = ast.parse(source)
    kinds = [type(node).__name__ for node in ast.walk(tree)]
    assert "ImportFrom" in kinds and "Import" in kinds
    fake = PACKAGE / "exo" / "sim" / "_probe_violation.py"
    fake.write_text(source, encoding="utf-8")
    try:
        found = _violations()
    finally:
        fake.unlink()
    assert "prefex_cli/exo/sim/_probe_violation.py:1: exo imports prefex_cli.session.clock" in found
    assert "prefex_cli/exo/sim/_probe_violation.py:2: imports rich (only cli/ may)" in found


def test_every_package_says_what_it_holds_and_may_import() -> None:
    for init in sorted(PACKAGE.rglob("__init__.py")):
        if init.parent == PACKAGE:
            continue
        doc = ast.get_docstring(ast.parse(init.read_text(encoding="utf-8")))
        assert doc and "May import" in doc, f"{init}: docstring must say what it may import"


def _module_graph() -> dict[str, set[str]]:
    """Every prefex module (a package by its __init__) and the prefex modules it imports."""
    modules: dict[str, Path] = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
        modules[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    graph: dict[str, set[str]] = {}
    for name, path in modules.items():
        graph[name] = set()
        for _, module in _imports(path):
            while module and module not in modules:
                module = module.rpartition(".")[0]
            # a module's own package (its __init__) is where it lives, not a dependency
            if module and module != name and not name.startswith(module + "."):
                graph[name].add(module)
    return graph


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan's algorithm)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    found: list[list[str]] = []

    def visit(node: str) -> None:
        index[node] = low[node] = len(index)
        stack.append(node)
        for other in sorted(graph.get(node, ())):
            if other not in index:
                visit(other)
                low[node] = min(low[node], low[other])
            elif other in stack:
                low[node] = min(low[node], index[other])
        if low[node] == index[node]:
            component = []
            while True:
                top = stack.pop()
                component.append(top)
                if top == node:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for node in sorted(graph):
        if node not in index:
            visit(node)
    return found


def test_no_module_imports_itself_through_others() -> None:
    """No import circle between modules, inside packages too (lazy imports count)."""
    assert _cycles(_module_graph()) == []


def test_the_cycle_check_sees_a_circle() -> None:
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
