"""A child process that answers commands over a pipe: the seam of the multi-process link rigs.

``PipedProcess(target, args, name)`` spawns ``target(*args, control)`` in a fresh interpreter
(``spawn``: nothing of the parent's threads or locks is copied). The child answers each command
it receives on ``control`` and, told "stop", sends a last answer and returns.
"""

from __future__ import annotations

import multiprocessing
from collections.abc import Callable
from typing import Any


class PipedProcess:
    def __init__(self, target: Callable[..., None], args: tuple[Any, ...], name: str) -> None:
        context = multiprocessing.get_context("spawn")
        self._control, child = context.Pipe()
        self._process = context.Process(target=target, args=(*args, child), daemon=True)
        self.name = name

    def start(self) -> None:
        self._process.start()

    def ask(self, command: str, timeout_s: float = 10.0) -> Any:
        self._control.send(command)
        return self.receive(timeout_s)

    def receive(self, timeout_s: float) -> Any:
        if not self._control.poll(timeout_s):
            raise AssertionError(f"the {self.name} did not answer within {timeout_s:g} s")
        return self._control.recv()

    def stop(self) -> Any:
        """Tell the child to stop; its last answer (None if it gave none in 10 s)."""
        last = None
        if self._process.is_alive():
            self._control.send("stop")
            if self._control.poll(10.0):
                last = self._control.recv()
        self._process.join(timeout=10.0)
        if self._process.is_alive():
            self._process.kill()
        return last
