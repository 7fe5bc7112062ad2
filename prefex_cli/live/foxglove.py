"""FoxgloveLive: the session file's channels, live, on Foxglove's own WebSocket server.

The SDK (``foxglove-sdk``, import ``foxglove``; the ``live`` extra) runs in a process of its
own, started when a server is opened (never when prefex starts): it advertises every channel of
the session file (same topics, schema names, JSON Schemas, ``json`` encoding) and the derived
live channels (derived.py), and its server sends each message to every client subscribed to
its channel, each client with its own queue of ``backlog`` messages (a viewer that stalls loses
its oldest queued messages; a viewer that connects late sees the messages from its
subscription on: the file has them all).

Why a process, and no thread: the simulator's 500 Hz controller is a Python thread of the
session's process, and it waits for the interpreter lock whenever another thread of that
process holds it, longest when that thread is preempted on a busy machine. Called on the
session's thread with a viewer connected, the SDK's log call holds that thread, and the lock,
for milliseconds at its slowest; with the SDK in its own process but a thread of ours feeding
its pipe, that thread still delays the ticks (bench/performance/foxglove.py measures it, with
and without a viewer). So :meth:`FoxgloveLive.message`, on the session's thread, appends the
message to what waits and writes what the pipe takes now to the SDK's process (``python -m
prefex_cli.live.foxglove``), never waiting (the pipe is non-blocking): what the process has not
read yet goes with the next message, or at :meth:`close`. Nothing else of ours runs in the
session's process but a thread blocked reading what the SDK's process tells (subscriptions).
The SDK's process runs 10 nicer than the session, in a session of its own (Ctrl-C is the
session's; the server stops when the session closes it or its pipe ends).
A failure of the SDK or its process stops the publishing, never the session: ``failure`` says
what happened.
"""

from __future__ import annotations

import contextlib
import importlib.util
import json
import os
import struct
import subprocess
import sys
import threading
import time
from collections.abc import Sequence
from types import ModuleType
from typing import IO, Any

import orjson

from ..errors import UsageError
from ..log.channels import CHANNELS, ChannelSpec

#: What to install when the SDK is missing.
INSTALL_HINT = "pip install 'prefex[live]'"
#: Foxglove's default port (the app's "Open connection" proposes ws://localhost:8765).
DEFAULT_PORT = 8765
DEFAULT_HOST = "127.0.0.1"
#: Messages queued per client before its oldest are dropped: about a minute of a real-time
#: session (about 75 messages a second), and a whole short session on the virtual clock,
#: where the session outruns any viewer.
REAL_TIME_BACKLOG = 4096
FAST_BACKLOG = 1 << 16
#: Bytes waiting for the SDK's process before new messages are dropped (it reads them at
#: once; only a stuck process lets them pile up).
PIPE_BACKLOG_BYTES = 64 << 20
SERVER_NAME = "prefex"
#: How long a closing server lets a subscribed viewer receive what is still queued for it.
LINGER_S = 0.5
START_TIMEOUT_S = 60.0
#: How much nicer than the session the SDK's process runs (os.nice).
NICE = 10
#: A message to the SDK's process: payload length, channel index, log time (ns); the payload.
_FRAME = struct.Struct("<IHQ")
_STOP = 0xFFFFFFFF  # the length that says: no more messages


def load_foxglove(option: str = "--foxglove") -> ModuleType:
    """The SDK's module; one-line UsageError naming ``option`` when it is not installed."""
    try:
        import foxglove
    except ImportError:
        raise UsageError(
            f"{option}: live viewing needs Foxglove's SDK, the foxglove-sdk package "
            f"({INSTALL_HINT})"
        ) from None
    return foxglove


def _check_installed(option: str) -> None:
    """The same error as load_foxglove, without importing the SDK in the session's process."""
    try:
        found = importlib.util.find_spec("foxglove") is not None
    except (ImportError, ValueError):  # a broken or blocked package
        found = False
    if not found:
        load_foxglove(option)  # raises the one-line UsageError


class FoxgloveLive:
    """A running Foxglove WebSocket server with the session's channels; a LiveSink.

    ``port`` 0 picks a free port (``port`` then says which). Close it with :meth:`close` (or
    use it as a context manager): the server stops and its clients are disconnected.
    """

    def __init__(
        self,
        host: str = DEFAULT_HOST,
        port: int = DEFAULT_PORT,
        *,
        backlog: int = REAL_TIME_BACKLOG,
        extra_channels: Sequence[ChannelSpec] = (),
        option: str = "--foxglove",
    ) -> None:
        _check_installed(option)
        self.host = host
        self.failure: str | None = None
        self.messages_sent = 0
        self.messages_dropped = 0
        specs = (*CHANNELS, *extra_channels)
        self._index = {spec.topic: k for k, spec in enumerate(specs)}
        self._subscriptions: dict[str, int] = {}
        self._process = subprocess.Popen(
            [sys.executable, "-m", "prefex_cli.live.foxglove"],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL,  # the SDK's own log lines would break the live display
            start_new_session=True,  # Ctrl-C is the session's: it closes the server itself
        )
        assert self._process.stdin is not None and self._process.stdout is not None
        self._stdin: IO[bytes] = self._process.stdin
        self._stdout: IO[bytes] = self._process.stdout
        setup = {
            "host": host,
            "port": port,
            "backlog": backlog,
            "channels": [[s.topic, s.schema_name, orjson.dumps(s.schema).decode()] for s in specs],
        }
        self.port = self._started(orjson.dumps(setup), host, port, option)
        # the pipe never blocks the session: what the SDK's process has not read yet waits here
        self._fd = self._stdin.fileno()
        os.set_blocking(self._fd, False)
        self._unsent = bytearray()
        self._closed = False
        self._reader = threading.Thread(target=self._read_all, name="foxglove-in", daemon=True)
        self._reader.start()

    def _started(self, setup: bytes, host: str, port: int, option: str) -> int:
        """The port the SDK's process listens on, or its one-line error."""
        answer: dict[str, Any] = {}
        try:
            self._stdin.write(struct.pack("<I", len(setup)) + setup)
            self._stdin.flush()
            answer = json.loads(self._stdout.readline() or b"{}")
        except (OSError, ValueError):
            pass
        if "port" in answer:
            return int(answer["port"])
        self._end_process()
        if "error" in answer:
            raise UsageError(f"{option}: cannot listen on {host}:{port} ({answer['error']})")
        raise UsageError(f"{option}: Foxglove's SDK did not start ({self._process.returncode})")

    @property
    def url(self) -> str:
        """What to type in the Foxglove app's "Open connection" (Foxglove WebSocket)."""
        host = f"[{self.host}]" if ":" in self.host else self.host
        return f"ws://{host}:{self.port}"

    @property
    def topics(self) -> tuple[str, ...]:
        return tuple(self._index)

    def viewers(self, topic: str) -> int:
        """How many clients are subscribed to ``topic`` now (as the server last told)."""
        return self._subscriptions.get(topic, 0)

    def message(self, topic: str, log_time_ns: int, payload: bytes) -> None:
        """Queue one message for the SDK and return (the writer thread sends it on)."""
        if self.failure is not None or self._closed:
            return
        if len(self._unsent) > PIPE_BACKLOG_BYTES:  # the SDK's process reads nothing: drop
            self.messages_dropped += 1
            return
        self._unsent += _FRAME.pack(len(payload), self._index[topic], int(log_time_ns))
        self._unsent += payload
        self.messages_sent += 1
        self._write()

    def _write(self) -> None:
        """As much of what waits as the pipe takes now (never blocking)."""
        try:
            written = os.write(self._fd, self._unsent)
        except BlockingIOError:
            return
        except OSError as exc:  # the SDK's process is gone
            self.failure = self.failure or f"Foxglove live view: its process stopped ({exc})"
            self._unsent.clear()
            return
        del self._unsent[:written]

    def publish(self, topic: str, value: dict[str, Any], log_time_ns: int) -> None:
        """A derived message, as JSON (NaN becomes null)."""
        self.message(topic, log_time_ns, orjson.dumps(value, option=orjson.OPT_SERIALIZE_NUMPY))

    def close(self) -> None:
        """Stop the server once what was queued is sent; with a viewer subscribed, the SDK's
        process first has LINGER_S to send what it still queues (the session's last messages)."""
        if self._closed:
            return
        self._closed = True
        if self.failure is None:
            os.set_blocking(self._fd, True)  # the rest, then the stop
            self._unsent += _FRAME.pack(_STOP, 0, 0)
            with contextlib.suppress(OSError):
                while self._unsent:
                    del self._unsent[: os.write(self._fd, self._unsent)]
        with contextlib.suppress(OSError):
            self._stdin.close()
        try:
            self._process.wait(timeout=30.0 + LINGER_S)
        except subprocess.TimeoutExpired:
            self._end_process()
        self._reader.join(timeout=5.0)
        with contextlib.suppress(OSError):
            self._stdout.close()

    def __enter__(self) -> FoxgloveLive:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- the threads ----------------------------------------------------------------------

    def _end_process(self) -> None:
        with contextlib.suppress(OSError):
            self._stdin.close()
        try:
            self._process.wait(timeout=5.0)
        except subprocess.TimeoutExpired:
            self._process.kill()
            self._process.wait(timeout=5.0)

    def _read_all(self) -> None:
        """What the SDK's process tells: subscriptions, a failure."""
        with contextlib.suppress(OSError, ValueError):
            for line in self._stdout:
                what = json.loads(line)
                if "subscribed" in what:
                    self._subscriptions[what["subscribed"]] = int(what["clients"])
                elif "failure" in what:
                    self.failure = self.failure or str(what["failure"])


# -- the SDK's process ------------------------------------------------------------------------


class _Subscriptions:
    """The SDK's server listener: who is subscribed to what, told on stdout."""

    def __init__(self, tell: Any) -> None:
        self.tell = tell
        self.by_topic: dict[str, set[int]] = {}

    def on_subscribe(self, client: Any, channel: Any) -> None:
        self.by_topic.setdefault(channel.topic, set()).add(int(client.id))
        self.tell({"subscribed": channel.topic, "clients": len(self.by_topic[channel.topic])})

    def on_unsubscribe(self, client: Any, channel: Any) -> None:
        self.by_topic.get(channel.topic, set()).discard(int(client.id))
        self.tell({"subscribed": channel.topic, "clients": len(self.by_topic[channel.topic])})


def _read_exact(stream: IO[bytes], size: int) -> bytes:
    data = stream.read(size)
    if len(data) != size:
        raise EOFError
    return data


def serve(stdin: IO[bytes], stdout: IO[bytes]) -> None:
    """The SDK's process: read the setup, start the server and its channels, tell the port,
    then log every message read from ``stdin`` until the stop or the pipe's end."""
    lock = threading.Lock()

    def tell(what: dict[str, Any]) -> None:
        with lock, contextlib.suppress(OSError, ValueError):
            stdout.write(orjson.dumps(what) + b"\n")
            stdout.flush()

    (size,) = struct.unpack("<I", _read_exact(stdin, 4))
    setup = orjson.loads(_read_exact(stdin, size))
    listener = _Subscriptions(tell)
    try:
        fox = load_foxglove()
        context = fox.Context()
        server = fox.start_server(
            name=SERVER_NAME,
            host=setup["host"],
            port=setup["port"],
            context=context,
            server_listener=listener,
            message_backlog_size=setup["backlog"],
        )
        logs = [
            fox.Channel(
                topic,
                schema=fox.Schema(name=name, encoding="jsonschema", data=schema.encode()),
                message_encoding="json",
                context=context,
            ).base.log
            for topic, name, schema in setup["channels"]
        ]
    except Exception as exc:  # a port in use, an address not local, ...
        tell({"error": str(exc)})
        return
    tell({"port": int(server.port)})
    try:
        while True:
            size, index, log_time_ns = _FRAME.unpack(_read_exact(stdin, _FRAME.size))
            if size == _STOP:
                break
            logs[index](_read_exact(stdin, size), log_time_ns)
    except EOFError:
        pass  # the session's process is gone: stop
    except Exception as exc:  # the SDK's own error: tell, stop publishing
        tell({"failure": f"Foxglove live view: {type(exc).__name__}: {exc}"})
    if any(listener.by_topic.values()):
        time.sleep(LINGER_S)
    server.stop()


if __name__ == "__main__":
    # below the session's priority: the SDK's wake-ups should not preempt the session's
    # thread (which the simulator's 500 Hz controller thread waits on for the interpreter lock)
    with contextlib.suppress(OSError):
        os.nice(NICE)
    serve(sys.stdin.buffer, sys.stdout.buffer)
