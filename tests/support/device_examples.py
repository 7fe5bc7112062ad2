"""Registering the examples/ device packages without pip: their source on the path and a
``.dist-info`` with their own entry points, so importlib.metadata discovers them for real.

``registered(site, example)`` writes ``site/<dist>-<version>.dist-info/{METADATA,
entry_points.txt}`` from the example's pyproject.toml; ``example_path(site)`` is the
PYTHONPATH (the examples' source folders, the site, the repository) a subprocess needs.
"""

from __future__ import annotations

import os
import tomllib
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
EXAMPLES = REPO / "examples"
HOST_PLUGIN = EXAMPLES / "host-plugin"
HARDWARE_BACKEND = EXAMPLES / "hardware-backend"


def registered(site: Path, example: Path) -> str:
    """Write the example's distribution metadata into ``site``; returns its name."""
    project = tomllib.loads((example / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    name, version = project["name"], project["version"]
    info = site / f"{name.replace('-', '_')}-{version}.dist-info"
    info.mkdir(parents=True, exist_ok=True)
    (info / "METADATA").write_text(
        f"Metadata-Version: 2.1\nName: {name}\nVersion: {version}\n", encoding="utf-8"
    )
    lines = []
    for group, points in project["entry-points"].items():
        lines.append(f"[{group}]")
        lines += [f"{point} = {target}" for point, target in points.items()]
    (info / "entry_points.txt").write_text("\n".join(lines) + "\n", encoding="utf-8")
    return str(name)


def register_broken(site: Path, group: str, name: str, target: str) -> None:
    """A distribution whose plug-in ``name`` points at ``target`` (e.g. a missing module)."""
    info = site / "broken_plugin-0.1.dist-info"
    info.mkdir(parents=True, exist_ok=True)
    (info / "METADATA").write_text(
        "Metadata-Version: 2.1\nName: broken-plugin\nVersion: 0.1\n", encoding="utf-8"
    )
    (info / "entry_points.txt").write_text(f"[{group}]\n{name} = {target}\n", encoding="utf-8")


def example_environment(site: Path) -> dict[str, str]:
    """os.environ with PYTHONPATH = the examples' sources, ``site`` and the repository."""
    paths = [str(HOST_PLUGIN), str(HARDWARE_BACKEND), str(site), str(REPO)]
    env = {**os.environ}
    env.pop("PREFEX_FAILPOINT", None)
    if env.get("PYTHONPATH"):
        paths.append(env["PYTHONPATH"])
    env["PYTHONPATH"] = os.pathsep.join(paths)
    return env


def code_lines(path: Path) -> int:
    """Lines that are neither blank nor comments (docstrings count)."""
    return sum(
        1
        for line in path.read_text(encoding="utf-8").splitlines()
        if line.strip() and not line.strip().startswith("#")
    )
