"""``python -m prefex_cli`` is the ``prefex`` command."""

from .cli.main import main

main()
