"""Test agent for the force-feedback integration tests; runs inside the test's network namespace.

The pytest process cannot reach a namespace's loopback, so this agent does the Zenoh and
CAN side for it: it publishes on the fabric and listens on the udp_multicast CAN bus, and
answers one JSON line per JSON-line request on stdin/stdout:

  {"op": "stream", "forces_n": [15 floats], "rate_hz": 200}   publish continuously (replaces)
  {"op": "stop_stream"}
  {"op": "put", "key": "robot/fingertip_force", "type": "FingertipForce",
   "fields": {"forces_n": [...]}}                              one message, NOT validated
  {"op": "frames", "clear": true}       all CAN frames seen: [[t_s, id, data_hex], ...]
  {"op": "feedback"}                    forces of the last operator/feedback seen (or null)
  {"op": "feedback_src"}                [src_t_ns of the last feedback, whether this agent
                                        published a FingertipForce with that src_t_ns]
  {"op": "metrics", "service": "exoskeleton_driver", "wait_s": 1.5}
  {"op": "control", "action": "clear_fault"}   a control/<action> query -> [ok, message]
  {"op": "now"}                         wall clock [s]
"""

from __future__ import annotations

import collections
import json
import sys
import threading
import time

import numpy as np


def main() -> int:
    from common.can.bus import open_bus
    from common.config import ZenohConfig
    from common.messages import FingertipFeedback, FingertipForce, MessageError, Metrics
    from common.transport import call_control, open_session

    types = {"FingertipForce": FingertipForce, "FingertipFeedback": FingertipFeedback}
    bus = open_bus("udp_multicast")
    session = open_session(ZenohConfig(), None)  # a tool on the loopback mesh
    lock = threading.Lock()
    frames: list[list] = []
    latest: dict[str, object] = {"feedback": None, "src_t_ns": None}
    published_src: collections.deque[int] = collections.deque(maxlen=5000)
    metrics: dict[str, dict] = {}

    def can_listener() -> None:
        while True:
            msg = bus.recv(0.1)
            if msg is None or msg.is_error_frame:
                continue
            with lock:
                frames.append([msg.timestamp, msg.arbitration_id, bytes(msg.data).hex()])

    def on_feedback(sample) -> None:
        try:
            fb = FingertipFeedback.decode(sample.payload.to_bytes())
        except MessageError:
            return  # the tests put bad feedback on purpose
        with lock:
            latest["feedback"] = fb.forces_n.tolist()
            latest["src_t_ns"] = fb.src_t_ns

    def on_metrics(sample) -> None:
        m = Metrics.decode(sample.payload.to_bytes())
        with lock:
            metrics[m.service] = {"counters": m.counters, "values": m.values}

    threading.Thread(target=can_listener, daemon=True).start()
    session.declare_subscriber("teleop/sim/operator/feedback", on_feedback)
    session.declare_subscriber("teleop/sim/metrics/*", on_metrics)
    force_pub = session.declare_publisher("teleop/sim/robot/fingertip_force")
    pubs: dict[str, object] = {}
    stream: dict[str, object] = {"stop": None}

    def start_stream(forces_n: list[float], rate_hz: float) -> None:
        stop = threading.Event()
        msg = FingertipForce(forces_n=np.array(forces_n, dtype=float))

        def loop() -> None:
            seq = 0
            while not stop.is_set():
                seq += 1
                msg.stamped(seq)
                msg.src_t_ns = msg.t_ns
                with lock:
                    published_src.append(msg.src_t_ns)
                force_pub.put(msg.encode())
                stop.wait(1.0 / rate_hz)

        threading.Thread(target=loop, daemon=True).start()
        stream["stop"] = stop

    def stop_stream() -> None:
        if stream["stop"] is not None:
            stream["stop"].set()
            stream["stop"] = None

    print(json.dumps({"ready": True}), flush=True)
    for line in sys.stdin:
        req = json.loads(line)
        op = req["op"]
        reply: object
        if op == "stream":
            stop_stream()
            start_stream(req["forces_n"], float(req.get("rate_hz", 200.0)))
            reply = True
        elif op == "stop_stream":
            stop_stream()
            reply = True
        elif op == "put":
            cls = types[req["type"]]
            fields = {k: np.array(v, dtype=float) for k, v in req["fields"].items()}
            msg = cls(**fields).stamped(1)
            msg.src_t_ns = msg.t_ns
            key = f"teleop/sim/{req['key']}"
            if key not in pubs:
                pubs[key] = session.declare_publisher(key)
            pubs[key].put(msg.encode())  # encode() does not validate: bad values go out
            reply = True
        elif op == "frames":
            with lock:
                reply = list(frames)
                if req.get("clear", True):
                    frames.clear()
        elif op == "feedback":
            with lock:
                reply = latest["feedback"]
        elif op == "feedback_src":
            with lock:
                reply = [latest["src_t_ns"], latest["src_t_ns"] in published_src]
        elif op == "metrics":
            service = req["service"]
            with lock:
                metrics.pop(service, None)
            deadline = time.monotonic() + float(req.get("wait_s", 2.0))
            reply = None
            while time.monotonic() < deadline and reply is None:
                time.sleep(0.05)
                with lock:
                    reply = metrics.get(service)
        elif op == "control":
            r = call_control(session, "sim", req["action"])
            reply = [r.ok, r.message]
        elif op == "now":
            reply = time.time()
        else:
            reply = {"error": f"unknown op {op!r}"}
        print(json.dumps({"reply": reply}), flush=True)
    stop_stream()
    session.close()
    bus.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
