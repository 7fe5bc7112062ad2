"""Device plug-ins: the entry-point groups that name exoskeletons and hardware backends.

Two groups, one rule. A distribution (prefex itself, a lab's package, an example under
``examples/``) registers an object under a group in its ``pyproject.toml``::

    [project.entry-points."prefex.exoskeletons"]
    mylab = "mylab_exo.plugin:open_exo"        # --exo mylab[:ARG]

    [project.entry-points."prefex.hardware"]
    mymotors = "mylab_motors.backend:open_backend"   # prefex exo serve --hardware mymotors[:CONFIG]

- ``prefex.exoskeletons``: ``open_exo(arg: str | None, context: ExoContext) -> Exoskeleton``,
  the whole device as a session drives it (``exo/device.py``). prefex's own ``sim`` (the
  simulator), ``tcp`` (the wire protocol's client: ``tcp://HOST:PORT``) and ``hardware`` (the
  device kit in this process: ``hardware:BACKEND[:CONFIG]``) are registered the same way.
- ``prefex.hardware``: ``open_backend(arg: str | None, context: HardwareContext) ->
  HardwareBackend``, only the physical input and output (``exo/hardware/backend.py``);
  prefex runs the controller, limits, watchdog, phase estimation and telemetry around it.

A spec is ``NAME`` or ``NAME:ARG`` (``ARG`` is everything after the first colon, given to the
plug-in as is; ``tcp://HOST:PORT`` is ``tcp`` with ``HOST:PORT``). An unknown name or a
plug-in that fails to import is one ``UsageError`` line naming it and what is installed.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass
from importlib.metadata import EntryPoint, entry_points
from pathlib import Path
from typing import Any

from ..clock import Clock
from ..errors import DeviceError, PrefexError, UsageError
from .device import DeviceSpec, Exoskeleton
from .hardware.backend import HardwareBackend, HardwareContext

EXOSKELETON_GROUP = "prefex.exoskeletons"
HARDWARE_GROUP = "prefex.hardware"

# What prefex's own pyproject registers: used only if the installed metadata lacks the group
# (an install older than the plug-ins), so a stale editable install still runs the simulator.
_BUILTIN = {
    EXOSKELETON_GROUP: {
        "sim": "prefex_cli.exo.builtin:open_simulator",
        "tcp": "prefex_cli.exo.builtin:open_network",
        "hardware": "prefex_cli.exo.builtin:open_hardware",
    },
    HARDWARE_GROUP: {
        "walker": "prefex_cli.exo.hardware.walker_backend:open_backend",
        "opensourceleg": "prefex_cli.exo.hardware.opensourceleg_backend:open_backend",
    },
}
_OPTION = {EXOSKELETON_GROUP: "--exo", HARDWARE_GROUP: "--hardware"}


@dataclass(frozen=True)
class ExoContext:
    """What a host plug-in (``prefex.exoskeletons``) is opened with.

    ``device`` is what a device needs of the session's protocol (its safety, lobe shape,
    rates, prior stride and the protocol's name), ``clock`` the session clock (a
    ``VirtualClock`` under ``--fast``: a plug-in that drives real hardware must refuse it with
    a UsageError), ``key_file`` the ``--key-file`` given, ``walker_seed`` the seed of a
    simulated walker (``--sim-seed``).
    """

    device: DeviceSpec
    clock: Clock
    key_file: Path | None = None
    walker_seed: int = 0


@dataclass(frozen=True)
class PluginInfo:
    """One installed plug-in as ``prefex exo list`` shows it."""

    group: str
    name: str
    target: str  # "module:attribute"
    distribution: str  # the installed distribution that registers it ("" if unknown)


def split_spec(spec: str) -> tuple[str, str | None]:
    """``NAME[:ARG]`` -> (NAME, ARG or None); ``tcp://H:P`` -> ("tcp", "H:P")."""
    name, colon, arg = spec.strip().partition(":")
    if arg.startswith("//"):
        arg = arg[2:]
    return name, (arg if colon else None)


def installed(group: str) -> list[PluginInfo]:
    """Every plug-in registered under ``group``, by name (the first registration wins)."""
    found: dict[str, PluginInfo] = {}
    for point in _entry_points(group):
        dist = getattr(point, "dist", None)
        found.setdefault(
            point.name, PluginInfo(group, point.name, point.value, dist.name if dist else "")
        )
    for name, target in _BUILTIN.get(group, {}).items():
        found.setdefault(name, PluginInfo(group, name, target, "prefex (built in)"))
    return [found[name] for name in sorted(found)]


def load(group: str, name: str) -> Callable[..., Any]:
    """The callable registered as ``name`` under ``group``; UsageError (one line) if there is
    none or it cannot be imported."""
    option = _OPTION.get(group, group)
    plugins = {info.name: info for info in installed(group)}
    info = plugins.get(name)
    if info is None:
        names = ", ".join(plugins) or "none"
        raise UsageError(
            f"{option} {name}: no plug-in named {name!r} is installed in {group} "
            f"(installed: {names}; `prefex exo list` shows them)"
        )
    try:
        module_name, _, attribute = info.target.partition(":")
        target: Any = importlib.import_module(module_name.strip())
        for part in attribute.strip().split(".") if attribute.strip() else []:
            target = getattr(target, part)
    except Exception as exc:  # any import-time failure of foreign code is one line
        raise UsageError(
            f"{option} {name}: the plug-in {info.target} failed to load "
            f"({type(exc).__name__}: {_one_line(exc)})"
        ) from None
    if not callable(target):
        raise UsageError(f"{option} {name}: the plug-in {info.target} is not callable")
    return target


def open_exoskeleton(spec: str, context: ExoContext) -> Exoskeleton:
    """The exoskeleton named by an ``--exo`` spec (``sim``, ``tcp://HOST:PORT``,
    ``NAME[:ARG]``), opened with ``context``. UsageError for an unknown or broken plug-in;
    a plug-in's own PrefexError passes through; any other exception it raises while opening
    becomes one DeviceError line naming it."""
    return _open(EXOSKELETON_GROUP, spec, context)


def open_hardware_backend(spec: str, context: HardwareContext) -> HardwareBackend:
    """The hardware backend named by a ``--hardware`` spec (``NAME[:CONFIG]``), opened with
    ``context``; errors as ``open_exoskeleton``."""
    return _open(HARDWARE_GROUP, spec, context)


def _open(group: str, spec: str, context: object) -> Any:
    name, arg = split_spec(spec)
    factory = load(group, name)
    try:
        return factory(arg, context)
    except PrefexError:
        raise
    except Exception as exc:  # foreign code: one line, never a traceback
        raise DeviceError(
            f"{_OPTION[group]} {spec}: the plug-in {name!r} failed to open "
            f"({type(exc).__name__}: {_one_line(exc)})"
        ) from None


def known_exoskeleton(spec: str) -> None:
    """UsageError unless ``spec`` names an installed exoskeleton plug-in (nothing is opened)."""
    name, _ = split_spec(spec)
    if not name:
        raise UsageError(f"--exo: expected sim, tcp://HOST:PORT or NAME[:ARG], got {spec!r}")
    if name not in {info.name for info in installed(EXOSKELETON_GROUP)}:
        load(EXOSKELETON_GROUP, name)  # raises the one line


def _entry_points(group: str) -> list[EntryPoint]:
    return list(entry_points(group=group))


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    return text or "no message"
