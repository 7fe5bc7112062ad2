"""A flood of clients without the key, for the pre-authentication tests and the flood bench.

``silent`` connections open and never send; ``slowloris`` ones send a HELLO one byte a second
(a valid magic, then bytes that will never carry a valid tag). Every connection the device
closes is opened again at once, so the flood keeps its size however fast the device sheds it.
One thread with a selector drives all of them, on loopback, from ``source`` (an address of
127.0.0.0/8, so a test can flood from one address and connect honestly from another).

``FloodProcess`` runs a ``Flood`` in a process of its own, as an attacker is another machine:
its work then never holds the interpreter lock of the device or of the honest host.
"""

from __future__ import annotations

import contextlib
import errno
import selectors
import socket
import threading
import time
from dataclasses import dataclass
from multiprocessing.connection import Connection
from types import TracebackType

from tests.support.piped_process import PipedProcess

_SLOW_BYTES = b"PFEX\x01\x01\x00\x00" + bytes(112)  # a HELLO header and payload, never a tag
_SLOW_PERIOD_S = 1.0


@dataclass(eq=False)
class _Attacker:
    sock: socket.socket
    slow: bool
    sent: int = 0
    next_send_s: float = 0.0


class Flood:
    """``with Flood(port, silent=200, slowloris=20) as flood:`` (see module doc)."""

    def __init__(
        self, port: int, silent: int = 200, slowloris: int = 20, source: str = "127.0.0.1"
    ) -> None:
        self.port = port
        self.source = source
        self.opened = 0  # connections opened, the first ones included
        self.shed = 0  # connections the device closed (and that were opened again)
        self._counts = (silent, slowloris)
        self._selector = selectors.DefaultSelector()
        self._attackers: list[_Attacker] = []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="flood", daemon=True)

    def __enter__(self) -> Flood:
        silent, slowloris = self._counts
        for index in range(silent + slowloris):
            self._open(slow=index >= silent)
        self._thread.start()
        return self

    def __exit__(
        self,
        kind: type[BaseException] | None,
        value: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        self._stop.set()
        self._thread.join(timeout=10.0)
        for attacker in self._attackers:
            attacker.sock.close()
        self._selector.close()

    def _open(self, slow: bool) -> None:
        sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        sock.setblocking(False)
        sock.bind((self.source, 0))
        code = sock.connect_ex(("127.0.0.1", self.port))
        if code not in (0, errno.EINPROGRESS, errno.EAGAIN):
            sock.close()
            return  # try again on the next round (see _top_up)
        attacker = _Attacker(sock, slow, next_send_s=time.monotonic() + _SLOW_PERIOD_S)
        self._attackers.append(attacker)
        self._selector.register(sock, selectors.EVENT_READ, attacker)
        self.opened += 1

    def _run(self) -> None:
        while not self._stop.is_set():
            for key, _ in self._selector.select(0.05):
                self._readable(key.data)
            now = time.monotonic()
            for attacker in self._attackers:
                if attacker.slow and now >= attacker.next_send_s:
                    attacker.next_send_s = now + _SLOW_PERIOD_S
                    index = attacker.sent % len(_SLOW_BYTES)
                    with contextlib.suppress(OSError):
                        attacker.sent += attacker.sock.send(_SLOW_BYTES[index : index + 1])
            self._top_up()

    def _readable(self, attacker: _Attacker) -> None:
        try:
            data = attacker.sock.recv(4096)
        except (BlockingIOError, InterruptedError):
            return
        except OSError:
            data = b""
        if data:
            return  # an ERROR frame on its way to the close
        self._selector.unregister(attacker.sock)
        attacker.sock.close()
        self._attackers.remove(attacker)
        self.shed += 1
        self._open(attacker.slow)

    def _top_up(self) -> None:
        silent, slowloris = self._counts
        slow_now = sum(a.slow for a in self._attackers)
        for _ in range(slowloris - slow_now):
            self._open(slow=True)
        for _ in range(silent - (len(self._attackers) - slow_now)):
            self._open(slow=False)


def _flood(port: int, silent: int, slowloris: int, control: Connection) -> None:
    with Flood(port, silent=silent, slowloris=slowloris) as flood:
        while control.recv() == "counts":
            control.send((flood.opened, flood.shed))
    control.send((flood.opened, flood.shed))


class FloodProcess:
    """``with FloodProcess(port, silent=200, slowloris=20) as flood:``; ``flood.counts()`` is
    (connections opened, connections the device shed) so far."""

    def __init__(self, port: int, silent: int = 200, slowloris: int = 20) -> None:
        self._child = PipedProcess(_flood, (port, silent, slowloris), "flood process")
        self.final: tuple[int, int] | None = None  # the counts when it stopped

    def __enter__(self) -> FloodProcess:
        self._child.start()
        self.counts()  # the flood's connections are open
        return self

    def __exit__(
        self,
        kind: type[BaseException] | None,
        value: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        self.final = self._child.stop()

    def counts(self) -> tuple[int, int]:
        opened, shed = self._child.ask("counts", 30.0)
        return int(opened), int(shed)
