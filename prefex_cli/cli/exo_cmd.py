"""``prefex exo serve|keygen``: the reference device server and the pre-shared key."""

from __future__ import annotations

from pathlib import Path

import typer

from .common import as_command, console, err_console, protocol_option

exo_app = typer.Typer(
    help="The networked exoskeleton: a reference device server and keys.", no_args_is_help=True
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
) -> None:
    """Serve the simulated exoskeleton over the wire protocol, in real time, until Ctrl-C.

    Prints `listening on tcp://HOST:PORT`, then logs connections and faults to stderr.
    """

    with as_command():
        from ..exo.link.auth import load_key
        from ..exo.server.server import DeviceServer, ServerConfig, serve_until_interrupted

        spec = protocol_option(protocol)
        key = load_key(key_file)

        def log(line: str) -> None:
            err_console.print(line, markup=False, soft_wrap=True)

        try:
            server = DeviceServer(
                spec, key, ServerConfig(host=host, port=port), walker_seed=walker_seed, log=log
            ).start()
        except OSError as exc:
            from ..errors import UsageError

            raise UsageError(f"cannot listen on {host}:{port} ({exc.strerror or exc})") from None
        typer.echo(f"listening on {server.address}")
        source = "--protocol" if protocol is not None else "the default; --protocol changes it"
        log(
            f"device {server.config.device_name!r}: its limits and lobe shape come from protocol "
            f"{spec.name!r} ({source}): torque limit {spec.safety.torque_limit_nm:g} Nm, "
            f"{spec.control_rate_hz:g} Hz; a host whose protocol needs more torque, another rate "
            f"or another lobe shape is refused when it connects; walker seed {walker_seed}; "
            "Ctrl-C stops"
        )
        serve_until_interrupted(server)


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
