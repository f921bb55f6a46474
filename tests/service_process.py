"""One service as its own process, and a test's Zenoh session watching its output and metrics."""

from __future__ import annotations

import threading

from common.config import ZenohConfig
from common.messages import Message, Metrics
from common.transport import MetricsRegistry, Publisher, call_control, full_key, open_session
from common.transport.session import close_session
from tests.conftest import Processes, free_port, wait_for


class ServiceProcess:
    """``teleop run <service>`` on a free loopback port; collects ``output_key`` and metrics.

    Args:
        processes: the test's process reaper (fixture).
        rig: the test's rig.
        service: the service to run.
        output_key / output_type: the key the service publishes and its message type.
        extra: more command-line arguments for the service.
    """

    def __init__(self, processes: Processes, rig: str, service: str, output_key: str,
                 output_type: type[Message], *extra: str) -> None:
        self.rig = rig
        self.service = service
        self._output_type = output_type
        endpoint = f"tcp/127.0.0.1:{free_port()}"
        self.proc = processes.teleop("run", service, "--rig", rig, "--mode", "peer",
                                     "--listen", endpoint, "--log-level", "warning",
                                     "--set", "metrics_period_s=0.2", *extra)
        self.session = open_session(ZenohConfig(mode="peer", connect=[endpoint]))
        self.outputs: list[Message] = []
        self.metrics: list[Metrics] = []
        self._lock = threading.Lock()
        self._subs = [
            self.session.declare_subscriber(full_key(rig, output_key), self._on_output),
            self.session.declare_subscriber(full_key(rig, f"metrics/{service}"),
                                            self._on_metrics),
        ]
        self._registry = MetricsRegistry()

    def publisher(self, relative_key: str, msg_type: type[Message]) -> Publisher:
        """A typed publisher on the service's rig."""
        return Publisher(self.session, full_key(self.rig, relative_key), msg_type,
                         self._registry, relative_key)

    def wait_up(self, *inputs: Publisher, timeout_s: float = 30.0) -> None:
        """Wait for the service's first metrics and for its subscribers to match the
        ``inputs`` publishers (else the first samples reach nobody); fail with its stderr if
        it died."""
        wait_for(lambda: self.metrics or self.proc.poll() is not None, timeout_s,
                 what=f"{self.service} metrics")
        assert self.proc.poll() is None, self.proc.stderr.read().decode()[-2000:]
        wait_for(lambda: all(p.has_subscribers() for p in inputs), timeout_s,
                 what=f"{self.service}'s subscribers to match the test's publishers")

    def _on_output(self, sample) -> None:
        with self._lock:
            self.outputs.append(self._output_type.decode(sample.payload.to_bytes()))

    def _on_metrics(self, sample) -> None:
        with self._lock:
            self.metrics.append(Metrics.decode(sample.payload.to_bytes()))

    def count(self) -> int:
        with self._lock:
            return len(self.outputs)

    def last(self) -> Message:
        with self._lock:
            return self.outputs[-1]

    def wait_output(self, src_t_ns: int, timeout_s: float = 10.0) -> Message:
        """The output derived from the input stamped ``src_t_ns``."""
        wait_for(lambda: self.count() and self.last().src_t_ns == src_t_ns, timeout_s,
                 what=f"the {self.service} output of sample {src_t_ns}")
        return self.last()

    def control(self, action: str, **args):
        return call_control(self.session, self.rig, action, args, timeout_s=5.0)

    def close(self) -> None:
        for s in self._subs:
            s.undeclare()
        close_session(self.session)
