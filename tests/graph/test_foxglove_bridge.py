"""The Foxglove live view (picker_viz foxglove_bridge) as a real process: a WebSocket client (a small
RFC 6455 client below, subprotocol foxglove.sdk.v1) sees the graph's topics advertised with their ros2msg
schemas, subscribes to one and gets CDR messages that decode with mcap_ros2 from the advertised schema."""

from __future__ import annotations

import base64
import json
import os
import re
import socket
import struct
import time
from pathlib import Path
from typing import Any

from rosgraph import wait_for

PROCS = Path(__file__).parent / "procs"


class WsClient:
    """Just enough of a WebSocket client for the test: handshake, text/binary frames, masked sends."""

    def __init__(self, port: int, protocol: str, timeout: float = 10.0) -> None:
        self.sock = socket.create_connection(("127.0.0.1", port), timeout=timeout)
        key = base64.b64encode(os.urandom(16)).decode()
        self.sock.sendall((f"GET / HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nUpgrade: websocket\r\n"
                           f"Connection: Upgrade\r\nSec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n"
                           f"Sec-WebSocket-Protocol: {protocol}\r\n\r\n").encode())
        head = b""
        while b"\r\n\r\n" not in head:
            chunk = self.sock.recv(1)
            if not chunk:
                raise ConnectionError(f"handshake closed: {head!r}")
            head += chunk
        self.handshake = head.decode(errors="replace")

    def _exact(self, n: int) -> bytes:
        buf = b""
        while len(buf) < n:
            chunk = self.sock.recv(n - len(buf))
            if not chunk:
                raise ConnectionError("closed")
            buf += chunk
        return buf

    def recv(self) -> tuple[int, bytes]:
        b0, b1 = self._exact(2)
        n = b1 & 0x7F
        if n == 126:
            (n,) = struct.unpack("!H", self._exact(2))
        elif n == 127:
            (n,) = struct.unpack("!Q", self._exact(8))
        return b0 & 0x0F, self._exact(n)

    def send_text(self, text: str) -> None:
        data, mask = text.encode(), os.urandom(4)
        n = len(data)
        head = bytes([0x81]) + (bytes([0x80 | n]) if n < 126 else bytes([0x80 | 126]) + struct.pack("!H", n))
        self.sock.sendall(head + mask + bytes(b ^ mask[i % 4] for i, b in enumerate(data)))

    def close(self) -> None:
        self.sock.close()


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def test_live_view_advertises_and_streams(node, launch, run_script) -> None:  # noqa: ANN001
    from mcap_ros2._dynamic import generate_dynamic
    from picker_common import qos
    from picker_interfaces.msg import FruitArray

    got: list[Any] = []
    node.create_subscription(FruitArray, "global/stereo/fruits", got.append, qos.STATE)
    run_script(PROCS / "fruit_talker.py")
    wait_for(lambda: len(got) >= 1, 30.0, node, "fruit_talker")
    port = _free_port()
    bridge = launch("picker_viz", "foxglove_bridge", "-p", f"port:={port}")
    wait_for(lambda: f"ws://127.0.0.1:{port}" in bridge.output(), 30.0, node, "the bridge listening")

    ws = WsClient(port, "foxglove.sdk.v1")
    try:
        assert " 101 " in ws.handshake.splitlines()[0], ws.handshake
        assert re.search(r"(?im)^sec-websocket-protocol: foxglove\.sdk\.v1\r?$", ws.handshake), ws.handshake
        channels: dict[str, dict[str, Any]] = {}
        server_info: dict[str, Any] = {}
        deadline = time.monotonic() + 30.0
        while "/global/stereo/fruits" not in channels and time.monotonic() < deadline:
            op, payload = ws.recv()
            if op != 1:
                continue
            doc = json.loads(payload)
            if doc.get("op") == "serverInfo":
                server_info = doc
            elif doc.get("op") == "advertise":
                channels.update({c["topic"]: c for c in doc["channels"]})
        assert server_info.get("name") == "picker", server_info
        ch = channels["/global/stereo/fruits"]
        assert ch["encoding"] == "cdr" and ch["schemaName"] == "picker_interfaces/msg/FruitArray"
        assert ch["schemaEncoding"] == "ros2msg" and "MSG: picker_interfaces/Fruit" in ch["schema"]
        assert not any("/_" in t for t in channels)  # hidden topics stay out by default

        ws.send_text(json.dumps({"op": "subscribe", "subscriptions": [{"id": 7, "channelId": ch["id"]}]}))
        decode = generate_dynamic(ch["schemaName"], ch["schema"])[ch["schemaName"]]
        deadline = time.monotonic() + 30.0
        msg = None
        while msg is None and time.monotonic() < deadline:
            op, payload = ws.recv()
            if op == 2 and payload[0] == 0x01:  # binary "message data": opcode, subscription id, log time, CDR
                sub_id, _log_time = struct.unpack("<IQ", payload[1:13])
                assert sub_id == 7
                msg = decode(payload[13:])
        assert msg is not None, "no message data within 30 s"
        assert msg.header.frame_id == "base_link" and msg.fruits[0].id == "f0"
    finally:
        ws.close()
    assert bridge.alive(), bridge.output()
