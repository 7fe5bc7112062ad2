"""``prefex exo serve|keygen|list|check``: the reference device server (on the simulator or a
hardware backend), the pre-shared key, the installed device plug-ins, and the conformance check
of a device."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import typer

from .common import as_command, compact_table, console, err_console, protocol_option

if TYPE_CHECKING:
    from ..exo.check.verdicts import CheckReport

exo_app = typer.Typer(
    help="The networked exoskeleton: a reference device server, keys, and the device check.",
    no_args_is_help=True,
)


def register(app: typer.Typer) -> None:
    app.add_typer(exo_app, name="exo")


@exo_app.command(
    "serve", short_help="Serve the simulated exoskeleton over the wire protocol until Ctrl-C."
)
def serve(
    host: str = typer.Option(
        "127.0.0.1",
        "--host",
        help="Address to listen on (loopback by "
        "default; 0.0.0.0 exposes the device to the network).",
    ),
    port: int = typer.Option(
        0,
        "--port",
        min=0,
        max=65535,
        metavar="<int>",
        help="TCP port; 0 picks a free one (printed).",
    ),
    key_file: Path = typer.Option(
        ..., "--key-file", help="The pre-shared key (made by `prefex exo keygen`), mode 0600."
    ),
    walker_seed: int = typer.Option(
        0,
        "--walker-seed",
        min=0,
        metavar="<int>",
        help="Seed of the simulated person walking in the device.",
    ),
    protocol: Path | None = typer.Option(
        None,
        "--protocol",
        "-p",
        help="Protocol whose safety, rate and lobe shape the device runs.  [default: the paper's]",
    ),
    hardware: str | None = typer.Option(
        None,
        "--hardware",
        help="Run the device kit on a hardware backend, NAME[:CONFIG] (prefex exo list), "
        "in place of the simulator: e.g. opensourceleg:legs.yaml, or walker.",
    ),
) -> None:
    """Serve the exoskeleton over the wire protocol, in real time, until Ctrl-C: the
    simulator, or with --hardware the device kit on the exoskeleton's own motors.

    Prints `listening on tcp://HOST:PORT`, then logs connections and faults to stderr; with
    --hardware, the control loop's lateness when it stops.
    """

    with as_command():
        from ..clock import RealClock
        from ..exo.hardware.backend import HardwareContext
        from ..exo.hardware.kit import HardwareExo, lateness_summary
        from ..exo.link.auth import load_key
        from ..exo.plugins import open_hardware_backend
        from ..exo.server.server import DeviceServer, ServerConfig, serve_until_interrupted
        from ..session.device_spec import device_spec

        spec = protocol_option(protocol)
        device = device_spec(spec)
        key = load_key(key_file)

        def log(line: str) -> None:
            err_console.print(line, markup=False, soft_wrap=True)

        kit: HardwareExo | None = None
        if hardware is not None:
            clock = RealClock()
            backend = open_hardware_backend(hardware, HardwareContext(device, clock, walker_seed))
            try:
                kit = HardwareExo(device, clock, backend).start()
            except BaseException:
                backend.close()
                raise
        try:
            server = DeviceServer(
                device,
                key,
                ServerConfig(host=host, port=port),
                walker_seed=walker_seed,
                log=log,
                hardware=kit,
            ).start()
        except OSError as exc:
            from ..errors import UsageError

            if kit is not None:
                kit.close()
            raise UsageError(f"cannot listen on {host}:{port} ({exc.strerror or exc})") from None
        typer.echo(f"listening on {server.address}")
        source = "--protocol" if protocol is not None else "the default; --protocol changes it"
        what = f"walker seed {walker_seed}" if kit is None else f"hardware {hardware}"
        try:  # a Ctrl-C from here on stops the server the same way
            log(
                f"device {server.device.name!r}: its limits and lobe shape come from protocol "
                f"{spec.name!r} ({source}): torque limit {spec.safety.torque_limit_nm:g} Nm, "
                f"{spec.control_rate_hz:g} Hz; a host whose protocol needs more torque, another "
                f"rate or another lobe shape is refused when it connects; {what}; "
                "Ctrl-C stops"
            )
            serve_until_interrupted(server)
        except KeyboardInterrupt:
            server.stop()
        if kit is not None:
            log(lateness_summary(kit))


@exo_app.command("keygen")
def keygen(
    out: Path = typer.Option(
        ..., "--out", "-o", help="The key file to create (refuses to overwrite)."
    ),
) -> None:
    """Make a pre-shared key: 32 random bytes as hex, file mode 0600.

    Give the same file to the device (exo serve) and the host (session --key-file).
    """

    with as_command():
        from ..exo.link.auth import write_key_file

        path = write_key_file(out)
        console.print(f"Wrote a new key to {path} (mode 0600)", markup=False)


@exo_app.command("list", short_help="Show the installed device plug-ins and hardware backends.")
def list_plugins() -> None:
    """Show the installed device plug-ins: exoskeletons (--exo NAME[:ARG]) and hardware
    backends (prefex exo serve --hardware NAME[:CONFIG]), with what registers each."""

    with as_command():
        from ..exo.plugins import EXOSKELETON_GROUP, HARDWARE_GROUP, installed

        for group, title in (
            (EXOSKELETON_GROUP, "exoskeletons (--exo NAME[:ARG])"),
            (HARDWARE_GROUP, "hardware backends (prefex exo serve --hardware NAME[:CONFIG])"),
        ):
            console.print(f"{group}: {title}", markup=False)
            for info in installed(group):
                source = info.distribution or "unknown distribution"
                console.print(f"  {info.name:<16} {info.target}  ({source})", markup=False)


@exo_app.command("check", short_help="Check that a device keeps the safety and timing contract.")
def check(
    target: str = typer.Argument(
        ...,
        help="The device: tcp://HOST:PORT (over the wire protocol), or an exoskeleton plug-in "
        "as --exo names it (sim, hardware:BACKEND[:CONFIG], a lab's NAME[:ARG]; prefex exo "
        "list), driven in this process through the interface a session drives.",
    ),
    key_file: Path | None = typer.Option(
        None, "--key-file", help="The device's pre-shared key (needed for tcp://)."
    ),
    protocol: Path | None = typer.Option(
        None,
        "--protocol",
        "-p",
        help="Protocol whose limits, rate and lobe shape the device must keep.  "
        "[default: the paper's]",
    ),
    quick: bool = typer.Option(
        False, "--quick", help="A shorter run: each situation once, a short steady stretch."
    ),
    json_out: Path | None = typer.Option(None, "--json", help="Write the verdicts as JSON here."),
) -> None:
    """Check that a device keeps the contract: authentication, telemetry, latency, the torque
    limit, no torque step, safe stop, the heartbeat watchdog, invalid profiles, reconnection
    and the gait phase (docs/device-check.md).

    The device is driven with assistance on: nobody may wear it during the check. Prints a
    table (measured value, bound, verdict), a line naming each failure, and exits 1 if any
    item failed.
    """

    with as_command():
        import orjson

        from ..exo.check.run import CheckSettings, run_check
        from ..exo.check.target import open_target
        from ..exo.link.auth import load_key
        from ..session.device_spec import device_spec

        device = device_spec(protocol_option(protocol))
        key = load_key(key_file) if key_file is not None else None
        opened = open_target(target, key, device)
        try:
            report = run_check(
                opened,
                device,
                CheckSettings(quick=quick),
                progress=lambda step: err_console.print(f"  {step}", markup=False),
            )
        finally:
            opened.close()
        console.print(_check_table(report))
        for line in [*report.failures, *(f"note: {n}" for n in report.notes)]:
            console.print(line, markup=False)
        console.print(report.summary(), markup=False)
        if json_out is not None:
            json_out.write_bytes(orjson.dumps(report.to_json(), option=orjson.OPT_INDENT_2) + b"\n")
            console.print(f"Wrote {json_out}", markup=False)
        if not report.passed:
            raise typer.Exit(1)


def _check_table(report: CheckReport) -> object:
    from rich.text import Text

    table = compact_table(
        f"prefex exo check {report.target}",
        f"{report.device_name or 'no device'}, protocol {report.protocol!r}"
        + (", --quick" if report.quick else ""),
    )
    for column in ("item", "measured", "bound", "verdict"):
        table.add_column(column, overflow="fold")
    for item in report.items:
        style = "bold red" if item.line else "green"
        table.add_row(
            Text(item.name), Text(item.measured), Text(item.bound), Text(item.verdict.value, style)
        )
    return table
