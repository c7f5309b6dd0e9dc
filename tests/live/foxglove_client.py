"""An independent Foxglove WebSocket client for upright's live view, written from the
protocol's published specification (ws-protocol, subprotocol foxglove.websocket.v1) on the
`websockets` package only.

    foxglove_client.py read  PORT   # subscribe to every channel, read until the server closes,
                                    # print a JSON account of what arrived
    foxglove_client.py stall PORT   # subscribe to every channel, then never read again
    foxglove_client.py tune  PORT   # parameters: read them, ask for bad values, subscribe to
                                    # /timing, set a weight and a limit, later the stop latch
    foxglove_client.py readonly PORT  # ask for parameters of a read-only server, then read
    foxglove_client.py hwtune PORT  # a hardware node's parameters: read them, subscribe to
                                    # /timing, tighten a command limit, later the stop latch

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


async def request(ws, message):
    """Sends a JSON request and returns the next JSON reply (binary data frames are skipped)."""
    await ws.send(json.dumps(message))
    while True:
        reply = await ws.recv()
        if isinstance(reply, str):
            return json.loads(reply)


async def timing_frames(ws, count):
    """Waits until `count` more binary frames arrived (the loop has run that many cycles)."""
    seen = 0
    while seen < count:
        if not isinstance(await ws.recv(), str):
            seen += 1


async def until_closed(ws):
    """Reads until the server closes; returns the JSON messages that came."""
    texts = []
    try:
        while True:
            frame = await ws.recv()
            if isinstance(frame, str):
                texts.append(json.loads(frame))
    except websockets.ConnectionClosed:
        pass
    return texts


def timing_channel(advertise):
    return next(c["id"] for c in advertise["channels"] if c["topic"] == "/timing")


async def tune(port):
    async with websockets.connect(
        f"ws://127.0.0.1:{port}", subprotocols=[SUBPROTOCOL], ping_interval=None, max_size=None,
    ) as ws:
        info = json.loads(await ws.recv())
        advertise = json.loads(await ws.recv())
        out = {"capabilities": info.get("capabilities", [])}
        got = await request(ws, {"op": "getParameters", "parameterNames": [], "id": "all"})
        out["parameters"] = got
        bad = [
            [{"name": "lqr.q_diag[0]", "value": -1.0}],
            # A safety limit can be tightened, not loosened past the robot file's 0.5 rad.
            [{"name": "safety.tilt_limit", "value": 0.6}],
            [{"name": "no.such", "value": 1.0}],
            [{"name": "stop", "value": 1}],
            # One bad value refuses the whole request: the good weight must not be taken.
            [{"name": "lqr.q_diag[0]", "value": 5.0}, {"name": "lqr.r_diag[0]", "value": 0.0}],
        ]
        out["refusals"] = [
            await request(ws, {"op": "setParameters", "parameters": p, "id": f"bad{i}"})
            for i, p in enumerate(bad)
        ]
        out["after_refusals"] = await request(
            ws, {"op": "getParameters", "parameterNames": ["lqr.q_diag[0]"], "id": "q0"})
        await ws.send(json.dumps({
            "op": "subscribe",
            "subscriptions": [{"id": SUBSCRIPTION_BASE, "channelId": timing_channel(advertise)}],
        }))
        await timing_frames(ws, 20)
        out["set"] = await request(ws, {"op": "setParameters", "id": "weight", "parameters": [
            {"name": "lqr.q_diag[0]", "value": 1000.0, "type": "float64"},
            {"name": "actuators.belt_current.limit", "value": 0.5, "type": "float64"},
        ]})
        await timing_frames(ws, 20)
        out["stop"] = await request(ws, {"op": "setParameters", "id": "stop", "parameters": [
            {"name": "stop", "value": True},
        ]})
        out["after_stop"] = await until_closed(ws)
    print(json.dumps(out))


async def readonly(port):
    async with websockets.connect(
        f"ws://127.0.0.1:{port}", subprotocols=[SUBPROTOCOL], ping_interval=None, max_size=None,
    ) as ws:
        info = json.loads(await ws.recv())
        advertise = json.loads(await ws.recv())
        out = {"capabilities": info.get("capabilities", [])}
        out["get"] = await request(ws, {"op": "getParameters", "parameterNames": [], "id": "g"})
        out["set"] = await request(ws, {"op": "setParameters", "id": "s", "parameters": [
            {"name": "stop", "value": True}]})
        await ws.send(json.dumps({
            "op": "subscribe",
            "subscriptions": [{"id": SUBSCRIPTION_BASE, "channelId": timing_channel(advertise)}],
        }))
        out["after"] = await until_closed(ws)
    print(json.dumps(out))


async def hwtune(port):
    async with websockets.connect(
        f"ws://127.0.0.1:{port}", subprotocols=[SUBPROTOCOL], ping_interval=None, max_size=None,
    ) as ws:
        info = json.loads(await ws.recv())
        advertise = json.loads(await ws.recv())
        out = {"capabilities": info.get("capabilities", [])}
        out["parameters"] = await request(
            ws, {"op": "getParameters", "parameterNames": [], "id": "all"})
        # The weights are the controller node's: not a parameter here.
        out["weight"] = await request(ws, {"op": "setParameters", "id": "w", "parameters": [
            {"name": "lqr.q_diag[0]", "value": 5.0}]})
        await ws.send(json.dumps({
            "op": "subscribe",
            "subscriptions": [{"id": SUBSCRIPTION_BASE, "channelId": timing_channel(advertise)}],
        }))
        await timing_frames(ws, 20)
        out["set"] = await request(ws, {"op": "setParameters", "id": "limit", "parameters": [
            {"name": "actuators.belt_current.limit", "value": 0.5, "type": "float64"},
        ]})
        await timing_frames(ws, 20)
        out["stop"] = await request(ws, {"op": "setParameters", "id": "stop", "parameters": [
            {"name": "stop", "value": True},
        ]})
        out["after_stop"] = await until_closed(ws)
    print(json.dumps(out))


if __name__ == "__main__":
    mode, port = sys.argv[1], int(sys.argv[2])
    modes = {"read": read, "stall": stall, "tune": tune, "readonly": readonly, "hwtune": hwtune}
    asyncio.run(modes[mode](port))
