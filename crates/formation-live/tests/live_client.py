"""An independent Foxglove WebSocket client for the live server's test (tests/python_client.rs).

Connects with subprotocol foxglove.websocket.v1 (the `websockets` package), advertises
nothing, subscribes to the topic it is given, decodes the messages with the published
`foxglove-schemas-protobuf` classes and checks every value and log time against the formula the
Rust side published with:

    message i: log time t0 + dt * i (ns), the same as its timestamp; frame "world";
    pose k: position (xa * i + xb * k, ya * i + yb * k, 0), yaw ya_ * i + yb_ * k about z.

Usage: live_client.py URL TOPIC COUNT SPEC_JSON. Prints a JSON summary; exits 1 on a failed
check, 3 when a package is missing.
"""

import asyncio
import base64
import json
import math
import struct
import sys

try:
    import websockets
    from google.protobuf import descriptor_pb2
    from foxglove_schemas_protobuf.PosesInFrame_pb2 import PosesInFrame
except ImportError as e:  # the Rust test names the pip command
    print(f"missing package: {e}", file=sys.stderr)
    sys.exit(3)

SUBPROTOCOL = "foxglove.websocket.v1"


def check_schema(schema_b64):
    """The advertised schema is a FileDescriptorSet whose PosesInFrame has the fields of the
    published one."""
    fds = descriptor_pb2.FileDescriptorSet()
    fds.ParseFromString(base64.b64decode(schema_b64))
    ours = {
        (m.name, f.name, f.number, f.type)
        for file in fds.file
        for m in file.message_type
        if m.name == "PosesInFrame"
        for f in m.field
    }
    published = {("PosesInFrame", f.name, f.number, f.type) for f in PosesInFrame.DESCRIPTOR.fields}
    assert ours == published, f"schema fields {ours} != published {published}"


def check_message(payload, i, spec):
    msg = PosesInFrame()
    msg.ParseFromString(payload)
    t = spec["t0"] + spec["dt"] * i
    assert msg.timestamp.seconds * 1_000_000_000 + msg.timestamp.nanos == t, (i, msg.timestamp)
    assert msg.frame_id == "world", msg.frame_id
    assert len(msg.poses) == spec["robots"], (i, len(msg.poses))
    xa, xb = spec["x"]
    ya, yb = spec["y"]
    wa, wb = spec["yaw"]
    for k, p in enumerate(msg.poses):
        assert (p.position.x, p.position.y, p.position.z) == (xa * i + xb * k, ya * i + yb * k, 0.0), (i, k, p)
        yaw = wa * i + wb * k
        q = p.orientation
        expect = (0.0, 0.0, math.sin(0.5 * yaw), math.cos(0.5 * yaw))
        assert all(math.isclose(a, b, rel_tol=1e-14, abs_tol=1e-15) for a, b in zip((q.x, q.y, q.z, q.w), expect)), (i, k, q)


async def main(url, topic, count, spec):
    # max_queue=None: the library goes on reading after the last recv(), so the server's close
    # reply is not stuck behind unread data when the client leaves.
    connect = websockets.connect(url, subprotocols=[SUBPROTOCOL], max_size=None, max_queue=None, open_timeout=20)
    async with connect as ws:
        assert ws.subprotocol == SUBPROTOCOL, ws.subprotocol
        info = json.loads(await asyncio.wait_for(ws.recv(), 20))
        assert info["op"] == "serverInfo", info
        assert "time" in info["capabilities"], info
        assert info.get("sessionId"), info
        channel = None
        while channel is None:
            msg = json.loads(await asyncio.wait_for(ws.recv(), 20))
            assert msg["op"] == "advertise", msg
            channel = next((c for c in msg["channels"] if c["topic"] == topic), None)
        assert channel["encoding"] == "protobuf", channel
        assert channel["schemaName"] == "foxglove.PosesInFrame", channel
        assert channel["schemaEncoding"] == "protobuf", channel
        check_schema(channel["schema"])
        sub = 3
        await ws.send(json.dumps({"op": "subscribe", "subscriptions": [{"id": sub, "channelId": channel["id"]}]}))
        indices, times = [], []
        while len(indices) < count:
            frame = await asyncio.wait_for(ws.recv(), 20)
            if isinstance(frame, str):
                msg = json.loads(frame)
                assert msg["op"] != "status" or msg["level"] < 2, msg
                continue
            if frame[0] == 0x02:
                (t,) = struct.unpack_from("<Q", frame, 1)
                assert not times or t >= times[-1], "time goes forward"
                times.append(t)
                continue
            assert frame[0] == 0x01, frame[:1]
            s, t = struct.unpack_from("<IQ", frame, 1)
            assert s == sub, s
            i, rest = divmod(t - spec["t0"], spec["dt"])
            assert rest == 0 and i >= 0, t
            assert not indices or i == indices[-1] + 1, f"message {i} after {indices[-1]}: a gap"
            check_message(frame[13:], i, spec)
            indices.append(i)
        assert times, "time messages arrive"
        await ws.send(json.dumps({"op": "unsubscribe", "subscriptionIds": [sub]}))
        print(json.dumps({"first": indices[0], "last": indices[-1], "received": len(indices), "times": len(times)}))


if __name__ == "__main__":
    url, topic, count, spec = sys.argv[1], sys.argv[2], int(sys.argv[3]), json.loads(sys.argv[4])
    try:
        asyncio.run(main(url, topic, count, spec))
    except (AssertionError, TimeoutError, asyncio.TimeoutError) as e:
        print(f"check failed: {e!r}", file=sys.stderr)
        sys.exit(1)
