"""The ``prefex`` app with every command loaded: what tests and tools drive in process
(``typer.testing.CliRunner().invoke(app, [...])``). The ``prefex`` process itself loads only
the command it runs (:func:`prefex_cli.cli.main.main`)."""

from .main import make_app

app = make_app()
