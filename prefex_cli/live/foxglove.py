"""FoxgloveLive: the session file's channels, live, on Foxglove's own WebSocket server.

The SDK (``foxglove-sdk``, import ``foxglove``; the ``live`` extra) is imported when a server is
opened, never when prefex starts. The server is the SDK's: it advertises every channel of the
session file (same topics, schema names, JSON Schemas, ``json`` encoding) and the derived live
channels (derived.py), and sends each message to every client subscribed to its channel.

Costs the session nothing it can feel: :meth:`FoxgloveLive.message` hands the JSON bytes the
writer just wrote to the SDK, which queues them for each subscribed client and returns (a few
microseconds; nothing at all is done for a channel no client subscribed to); the SDK's own
threads do the sending. Each client has its own queue of ``backlog`` messages: a viewer that
stalls loses its oldest queued messages, never the session's time, and a viewer that connects
late sees the messages from its subscription on (the file has them all). A failure inside the
SDK stops the publishing, never the session: ``failure`` says what happened.
"""

from __future__ import annotations

import contextlib
import time
from collections.abc import Sequence
from types import ModuleType
from typing import Any

import orjson

from ..errors import UsageError
from ..log.channels import CHANNELS, ChannelSpec

#: What to install when the SDK is missing.
INSTALL_HINT = "pip install 'prefex[live]'"
#: Foxglove's default port (the app's "Open connection" proposes ws://localhost:8765).
DEFAULT_PORT = 8765
DEFAULT_HOST = "127.0.0.1"
#: Messages queued per client before its oldest are dropped: about a minute of a real-time
#: session (about 65 messages a second), and a whole short session on the virtual clock,
#: where the session outruns any viewer.
REAL_TIME_BACKLOG = 4096
FAST_BACKLOG = 1 << 16
SERVER_NAME = "prefex"
#: How long a closing server lets a subscribed viewer receive what is still queued for it.
LINGER_S = 0.5


class _Subscriptions:
    """The SDK's server listener: how many clients are subscribed to each topic now."""

    def __init__(self) -> None:
        self.by_topic: dict[str, set[int]] = {}

    def on_subscribe(self, client: Any, channel: Any) -> None:
        self.by_topic.setdefault(channel.topic, set()).add(int(client.id))

    def on_unsubscribe(self, client: Any, channel: Any) -> None:
        self.by_topic.get(channel.topic, set()).discard(int(client.id))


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
        fox = load_foxglove(option)
        self.host = host
        self.failure: str | None = None
        self.messages_sent = 0
        self._context = fox.Context()
        self._subscriptions = _Subscriptions()
        try:
            self._server = fox.start_server(
                name=SERVER_NAME,
                host=host,
                port=port,
                context=self._context,
                server_listener=self._subscriptions,
                message_backlog_size=backlog,
            )
        except Exception as exc:  # the SDK raises its own error for a port in use
            raise UsageError(f"{option}: cannot listen on {host}:{port} ({exc})") from None
        self.port = int(self._server.port)
        self._channels: dict[str, Any] = {}
        try:
            for spec in (*CHANNELS, *extra_channels):
                schema = fox.Schema(
                    name=spec.schema_name, encoding="jsonschema", data=orjson.dumps(spec.schema)
                )
                self._channels[spec.topic] = fox.Channel(
                    spec.topic, schema=schema, message_encoding="json", context=self._context
                )
        except BaseException:
            self._server.stop()
            raise
        self._closed = False

    @property
    def url(self) -> str:
        """What to type in the Foxglove app's "Open connection" (Foxglove WebSocket)."""
        host = f"[{self.host}]" if ":" in self.host else self.host
        return f"ws://{host}:{self.port}"

    @property
    def topics(self) -> tuple[str, ...]:
        return tuple(self._channels)

    def viewers(self, topic: str) -> int:
        """How many clients are subscribed to ``topic`` now (as the server last heard)."""
        return len(self._subscriptions.by_topic.get(topic, ()))

    def message(self, topic: str, log_time_ns: int, payload: bytes) -> None:
        """Hand one message to the SDK (it queues it per subscribed client and returns)."""
        if self.failure is not None or self._closed:
            return
        try:
            self._channels[topic].log(payload, log_time=int(log_time_ns))
        except Exception as exc:  # the SDK's own errors: stop publishing, keep the session
            self.failure = f"Foxglove live view: {type(exc).__name__}: {exc}"
            return
        self.messages_sent += 1

    def publish(self, topic: str, value: dict[str, Any], log_time_ns: int) -> None:
        """A derived message, as JSON (NaN becomes null)."""
        self.message(topic, log_time_ns, orjson.dumps(value, option=orjson.OPT_SERIALIZE_NUMPY))

    def close(self, linger_s: float = LINGER_S) -> None:
        """Stop the server; with a viewer subscribed, first ``linger_s`` for the SDK to send
        what it still queues for it (the session's last messages)."""
        if self._closed:
            return
        self._closed = True
        if any(self._subscriptions.by_topic.values()):
            time.sleep(linger_s)
        for channel in self._channels.values():
            with contextlib.suppress(Exception):  # what the SDK already dropped
                channel.close()
        self._server.stop()

    def __enter__(self) -> FoxgloveLive:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
