"""An independent subscriber to upright's Zenoh telemetry, on the official Zenoh Python API
(PyPI: eclipse-zenoh) only.

    subscribe.py ENDPOINT KEY_EXPR

Opens a peer session that connects to ENDPOINT (tcp/HOST:PORT), listens nowhere and does not
scout, subscribes to KEY_EXPR (such as `upright/cart/*`) and prints `ready` once the subscriber
is declared. It then reads a count N from its standard input (the messages the publisher says it
put on the network), waits for N samples and prints one JSON line per sample, in arrival order:
`{"key": ..., "encoding": ..., "payload": <the payload's text>}`. Exits 1 if the N samples do
not all arrive within the timeout (a bound for a hung run, not a measurement).
"""

import json
import queue
import sys

import zenoh

# Seconds to wait for the next sample after the count is known.
TIMEOUT_S = 60.0


def session(endpoint):
    config = zenoh.Config()
    for key, value in [
        ("mode", '"peer"'),
        ("connect/endpoints", json.dumps([endpoint])),
        ("listen/endpoints", "[]"),
        ("scouting/multicast/enabled", "false"),
        ("scouting/gossip/enabled", "false"),
    ]:
        config.insert_json5(key, value)
    return zenoh.open(config)


def main():
    endpoint, key_expr = sys.argv[1], sys.argv[2]
    samples = queue.Queue()
    with session(endpoint) as z:
        # A callback, not a bounded channel: no sample is dropped on this side.
        sub = z.declare_subscriber(
            key_expr,
            lambda s: samples.put((str(s.key_expr), str(s.encoding), s.payload.to_bytes())),
        )
        print("ready", flush=True)
        expected = int(sys.stdin.readline())
        got = []
        while len(got) < expected:
            try:
                got.append(samples.get(timeout=TIMEOUT_S))
            except queue.Empty:
                print(f"only {len(got)} of {expected} samples arrived", file=sys.stderr)
                sys.exit(1)
        sub.undeclare()
    for key, encoding, payload in got:
        print(json.dumps({"key": key, "encoding": encoding, "payload": payload.decode()}))


if __name__ == "__main__":
    main()
