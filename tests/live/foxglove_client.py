"""An independent Foxglove WebSocket client for upright's live view, written from the
protocol's published specification (ws-protocol, subprotocol foxglove.websocket.v1) on the
`websockets` package only.

    foxglove_client.py read  PORT   # subscribe to every channel, read until the server closes,
                                    # print a JSON account of what arrived
    foxglove_client.py stall PORT   # subscribe to every channel, then never read again

`read` checks each binary frame as the spec lays it out (opcode 1 = messageData, then the
subscription id as u32 little-endian, the log time as u64 little-endian, then the payload) and
that each JSON payload holds exactly the fields its advertised JSON schema names.
"""

import asyncio
import json
import socket
import struct
import sys

import websockets

SUBPROTOCOL = "foxglove.websocket.v1"
# Subscription ids of the client's own choosing, not the channel ids: the server must map them.
SUBSCRIPTION_BASE = 100


async def handshake(ws):
    """Reads serverInfo and advertise, subscribes to every advertised channel."""
    info = json.loads(await ws.recv())
    assert info["op"] == "serverInfo", info
    advertise = json.loads(await ws.recv())
    assert advertise["op"] == "advertise", advertise
    channels = {c["id"]: c for c in advertise["channels"]}
    subscriptions = {SUBSCRIPTION_BASE + i: cid for i, cid in enumerate(sorted(channels))}
    await ws.send(json.dumps({
        "op": "subscribe",
        "subscriptions": [{"id": sid, "channelId": cid} for sid, cid in subscriptions.items()],
    }))
    return info, channels, subscriptions


async def read(port):
    async with websockets.connect(
        f"ws://127.0.0.1:{port}", subprotocols=[SUBPROTOCOL], ping_interval=None,
        max_size=None, close_timeout=30,
    ) as ws:
        assert ws.subprotocol == SUBPROTOCOL, ws.subprotocol
        info, channels, subscriptions = await handshake(ws)
        fields = {cid: set(json.loads(c["schema"])["properties"]) for cid, c in channels.items()}
        seen = {cid: {"count": 0, "bad_fields": 0, "last": None, "last_time": None}
                for cid in channels}
        try:
            while True:
                frame = await ws.recv()
                if isinstance(frame, str):
                    continue  # status and other JSON messages
                assert frame[0] == 1, f"opcode {frame[0]}"
                sid, log_time = struct.unpack_from("<IQ", frame, 1)
                payload = json.loads(frame[13:])
                cid = subscriptions[sid]
                s = seen[cid]
                s["count"] += 1
                s["bad_fields"] += set(payload) != fields[cid]
                s["last"], s["last_time"] = payload, log_time
        except websockets.ConnectionClosed:
            pass
    out = {"server": info["name"], "channels": {}}
    for cid, c in channels.items():
        out["channels"][c["topic"]] = {
            "encoding": c["encoding"],
            "schemaName": c["schemaName"],
            "schemaEncoding": c.get("schemaEncoding"),
            "schema": c["schema"],
            **seen[cid],
        }
    print(json.dumps(out))


async def stall(port):
    # A small receive buffer and a one-message queue: the server's writes back up at once.
    sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
    sock.connect(("127.0.0.1", port))
    ws = await websockets.connect(
        f"ws://127.0.0.1:{port}", sock=sock, subprotocols=[SUBPROTOCOL], ping_interval=None,
        max_queue=1,
    )
    await handshake(ws)
    print("subscribed", flush=True)
    await asyncio.sleep(3600)  # never reads again; the test ends this process


if __name__ == "__main__":
    mode, port = sys.argv[1], int(sys.argv[2])
    asyncio.run({"read": read, "stall": stall}[mode](port))
