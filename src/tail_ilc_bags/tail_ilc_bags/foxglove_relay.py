"""Both names of the Foxglove WebSocket protocol on one port: the foxglove-sdk server
accepts only the subprotocol ``foxglove.sdk.v1``; clients that speak the ws-protocol
spec's ``foxglove.websocket.v1`` (Lichtblick, older Foxglove Studio) get HTTP 400 from
it. This relay listens on the user's port, accepts either name, and passes every frame
both ways, unchanged, to the SDK server on a loopback port of its own (the two names
carry the same messages)."""
from __future__ import annotations

import threading

from websockets.exceptions import ConnectionClosed
from websockets.sync.client import connect
from websockets.sync.server import serve

SUBPROTOCOLS = ["foxglove.sdk.v1", "foxglove.websocket.v1"]
UPSTREAM_SUBPROTOCOL = "foxglove.sdk.v1"


class ProtocolRelay:
    """A WebSocket server on ``host:port`` relaying each client to
    ``ws://127.0.0.1:<upstream_port>`` (the SDK server) in threads of its own."""

    def __init__(self, host: str, port: int, upstream_port: int):
        self.upstream = f"ws://127.0.0.1:{upstream_port}"
        self.server = serve(self._relay, host, port, subprotocols=SUBPROTOCOLS,
                            max_size=None, compression=None)
        self.port = self.server.socket.getsockname()[1]
        self.thread = threading.Thread(target=self.server.serve_forever, daemon=True,
                                       name="foxglove-relay")
        self.thread.start()

    def _relay(self, client) -> None:
        try:
            upstream = connect(self.upstream, subprotocols=[UPSTREAM_SUBPROTOCOL],
                               max_size=None, compression=None, open_timeout=10)
        except (OSError, ConnectionClosed, TimeoutError) as exc:
            client.close(1011, f"Foxglove server not reachable: {exc}")
            return
        with upstream:
            back = threading.Thread(target=_pump, args=(upstream, client), daemon=True)
            back.start()
            _pump(client, upstream)
            upstream.close()
            back.join(timeout=5)

    def stop(self) -> None:
        self.server.shutdown()
        self.thread.join(timeout=5)


def _pump(source, sink) -> None:
    """Frames from ``source`` to ``sink`` until either side closes."""
    try:
        for frame in source:
            sink.send(frame)
    except ConnectionClosed:
        pass
    finally:
        sink.close()
