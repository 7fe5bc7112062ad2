"""A real viewer for tests and benches: a WebSocket client speaking Foxglove's protocol.

It does what the Foxglove app does on "Open connection": it opens a WebSocket with Foxglove's
subprotocol (``foxglove.sdk.v1``, the name the SDK's server answers to; ``foxglove.websocket.v1``,
the older name of the same protocol, is offered too), reads ``serverInfo`` and the ``advertise``
messages (one channel each: id, topic, encoding, schemaName, schema, schemaEncoding),
subscribes to the channels it wants (``{"op": "subscribe", "subscriptions": [{id, channelId}]}``)
and then receives binary message data frames: opcode 0x01, the subscription id (uint32
little-endian), the log time (uint64 little-endian, ns) and the message's bytes.

``Viewer(url, topics)`` runs the client on its own thread and keeps, per topic, every message
received as ``(log_time_ns, payload)`` with its arrival (``time.time_ns()``). A viewer made
with ``read=False`` subscribes and then reads nothing more (its library holds at most one
message): a stalled viewer.
"""

from __future__ import annotations

import json
import struct
import threading
import time
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from mcap.reader import make_reader
from websockets.exceptions import ConnectionClosed
from websockets.sync.client import ClientConnection, connect

SUBPROTOCOLS = ["foxglove.sdk.v1", "foxglove.websocket.v1"]
_HEADER = struct.Struct("<BIQ")  # opcode, subscription id, log time


@dataclass
class Received:
    log_time_ns: int
    payload: bytes
    arrived_ns: int


@dataclass
class Viewer:
    url: str
    topics: Iterable[str] | None = None  # None: every channel advertised
    read: bool = True
    channels: dict[str, dict[str, Any]] = field(default_factory=dict)
    received: dict[str, list[Received]] = field(default_factory=dict)
    subprotocol: str | None = None
    closed_by_server: bool = False
    error: BaseException | None = None

    def __post_init__(self) -> None:
        self._wanted = None if self.topics is None else set(self.topics)
        self._by_subscription: dict[int, str] = {}
        self._subscribed = threading.Event()
        self._stop = threading.Event()
        self._lock = threading.Lock()
        self._connection: ClientConnection | None = None
        self._thread = threading.Thread(target=self._run, name="foxglove-viewer", daemon=True)

    def start(self, timeout_s: float = 30.0) -> Viewer:
        """Connect and subscribe; returns once subscribed to every wanted topic."""
        self._thread.start()
        if not self._subscribed.wait(timeout_s):
            raise AssertionError(f"viewer not subscribed within {timeout_s} s: {self.error!r}")
        return self

    def close(self) -> None:
        self._stop.set()
        if self._connection is not None:
            self._connection.close()
        self._thread.join(timeout=30.0)

    def __enter__(self) -> Viewer:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.close()

    def messages(self, topic: str) -> list[tuple[int, bytes]]:
        with self._lock:
            return [(m.log_time_ns, m.payload) for m in self.received.get(topic, [])]

    def count(self, topic: str | None = None) -> int:
        with self._lock:
            if topic is not None:
                return len(self.received.get(topic, []))
            return sum(len(v) for v in self.received.values())

    def _run(self) -> None:
        try:
            with connect(
                self.url,
                subprotocols=SUBPROTOCOLS,  # type: ignore[arg-type]
                max_size=None,
                max_queue=1 if not self.read else 1024,
                open_timeout=30,
                close_timeout=5 if self.read else 0.1,  # a stalled one hears no close
            ) as connection:
                self._connection = connection
                self.subprotocol = connection.subprotocol
                self._handshake(connection)
                if not self.read:
                    self._stop.wait()
                    return
                while not self._stop.is_set():
                    self._receive(connection.recv())
        except ConnectionClosed:
            self.closed_by_server = not self._stop.is_set()
        except BaseException as exc:  # shown by start() or the test
            self.error = exc

    def _handshake(self, connection: ClientConnection) -> None:
        """serverInfo, then advertise messages until every wanted topic is subscribed."""
        next_id = 1
        while True:
            message = connection.recv()
            if isinstance(message, bytes):
                self._receive(message)
                continue
            data = json.loads(message)
            if data.get("op") != "advertise":
                continue
            subscriptions = []
            for channel in data["channels"]:
                topic = channel["topic"]
                self.channels[topic] = channel
                if self._wanted is None or topic in self._wanted:
                    subscriptions.append({"id": next_id, "channelId": channel["id"]})
                    self._by_subscription[next_id] = topic
                    next_id += 1
            if subscriptions:
                connection.send(json.dumps({"op": "subscribe", "subscriptions": subscriptions}))
            if self._wanted is None or self._wanted <= set(self._by_subscription.values()):
                self._subscribed.set()
                return

    def _receive(self, message: str | bytes) -> None:
        if not isinstance(message, bytes) or not message or message[0] != 1:
            return
        _, subscription, log_time = _HEADER.unpack_from(message)
        topic = self._by_subscription.get(subscription)
        if topic is None:
            return
        got = Received(log_time, bytes(message[_HEADER.size :]), time.time_ns())
        with self._lock:
            self.received.setdefault(topic, []).append(got)


def file_messages(path: Path) -> dict[str, list[tuple[int, bytes]]]:
    """A session file's messages: topic -> [(log_time_ns, payload)] in the order written."""
    found: dict[str, list[tuple[int, bytes]]] = {}
    with open(path, "rb") as stream:
        for _, channel, message in make_reader(stream).iter_messages(log_time_order=False):
            found.setdefault(channel.topic, []).append((message.log_time, message.data))
    return found
