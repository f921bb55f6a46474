"""The life cycle every service shares: config → session → declare → run loop → clean shutdown.

A service subclasses :class:`Service`, declares its publishers/subscribers/queryables in
:meth:`Service.setup` through ``self.node``, and does periodic work in :meth:`Service.tick`
(called at ``rate_hz``; leave it None for a purely event-driven service). Handlers and
ticks run under ``self.node.lock``, one at a time.

    class Echo(Service):
        name = "echo"
        def setup(self):
            self.pub = self.node.publisher("demo/out", ImuSample)
            self.node.subscriber("demo/in", ImuSample, lambda m: self.pub.put(m, m.src_t_ns))

    sys.exit(run_service(Echo, load_config("echo")))

SIGINT/SIGTERM stop the loop; everything is undeclared and the session closed within 2 s
(if Zenoh's close hangs, the process exits anyway rather than hang).
"""

from __future__ import annotations

import argparse
import gc
import logging
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Sequence
from typing import ClassVar

from common.config import ConfigError, ServiceConfig, load_config
from common.transport.node import Node
from common.transport.session import close_session, open_session

log = logging.getLogger(__name__)
SHUTDOWN_BUDGET_S = 2.0
#: A loop that asked to wake at t and woke this much later [s] counts one ``tick.stalls``:
#: the OS did not run the process on time (a loaded machine), which tests and operators must
#: tell apart from slow service logic (a tick that overran its period: ``tick.overruns``).
TICK_STALL_S = 0.025


class Service:
    """Base class of every service. Override :meth:`setup`, and :meth:`tick` if periodic."""

    name: ClassVar[str] = "service"
    rate_hz: float | None = None

    def __init__(self, config: ServiceConfig, node: Node) -> None:
        self.config = config
        self.node = node

    def setup(self) -> None:
        """Declare publishers, subscribers and control queryables."""

    def tick(self, now_s: float) -> None:
        """Periodic work at ``rate_hz`` (``now_s``: monotonic clock [s])."""

    def metrics_values(self) -> dict[str, float | str]:
        """Gauges to add to each metrics publication (mode, rates, …)."""
        return {}

    def teardown(self) -> None:
        """Release devices; called once, before the session closes."""


class _Stop:
    def __init__(self) -> None:
        self.event = threading.Event()

    def install(self) -> None:
        if threading.current_thread() is not threading.main_thread():
            return  # signals can only be handled on the main thread (e.g. in tests)
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, lambda *_: self.event.set())


def setup_logging(level: str) -> None:
    """Log lines as ``time level service: message`` on stderr."""
    logging.basicConfig(level=getattr(logging, level.upper(), logging.INFO),
                        format="%(asctime)s %(levelname)s %(name)s: %(message)s",
                        stream=sys.stderr)


def run_service(service_cls: type[Service], config: ServiceConfig,
                stop: threading.Event | None = None) -> int:
    """Run ``service_cls`` until SIGINT/SIGTERM (or ``stop`` is set). Returns the exit code."""
    stopper = _Stop()
    if stop is not None:
        stopper.event = stop
    stopper.install()
    if config.realtime_priority:
        use_realtime_priority(config.realtime_priority)  # before Zenoh starts its threads
    session = open_session(config.zenoh, service_cls.name)
    node = Node(session, config.rig, service_cls.name)
    service = service_cls(config, node)
    code = 0
    try:
        service.setup()
        # Everything set up so far (models, solvers, sessions) lives for the whole run: keep
        # it out of the cyclic collector, whose full passes over it were the latency tails'
        # millisecond pauses. Per-message garbage is still collected.
        gc.collect()
        gc.freeze()
        log.info("%s up on rig %r (%s mode)", service_cls.name, config.rig, config.zenoh.mode)
        _loop(service, node, config, stopper.event)
    except Exception:
        log.exception("%s failed", service_cls.name)
        code = 1
    finally:
        deadline = time.monotonic() + SHUTDOWN_BUDGET_S
        node.close_inputs()  # no handler may run into a torn-down backend or solver
        try:
            with node.lock:
                service.teardown()
        except Exception:
            log.exception("%s teardown failed", service_cls.name)
        node.close()
        closed = close_session(session, max(0.1, deadline - time.monotonic() - 0.2))
        log.info("%s down", service_cls.name)
        if not closed:
            logging.shutdown()
            os._exit(code)  # a stuck zenoh close must not keep the process alive
    return code


def use_realtime_priority(priority: int) -> bool:
    """Put this process under SCHED_FIFO at ``priority`` (1-99); threads it starts later
    inherit it. Returns False, with a warning, where the OS refuses (no CAP_SYS_NICE)."""
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except (PermissionError, AttributeError, OSError) as exc:
        log.warning("realtime_priority=%d refused (%s): running under the normal scheduler; "
                    "grant CAP_SYS_NICE or set realtime_priority=0", priority, exc)
        return False
    return True


def granted_realtime_priority(priority: int) -> int:
    """``priority`` if this process may use SCHED_FIFO at it (tried, then undone), else 0
    (also for ``priority`` 0): what a benchmark can ask its processes for."""
    if priority <= 0:
        return 0
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except (PermissionError, AttributeError, OSError):
        return 0
    os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
    return priority


def _loop(service: Service, node: Node, config: ServiceConfig, stop: threading.Event) -> None:
    period_s = 1.0 / service.rate_hz if service.rate_hz else None
    metrics_period_s = config.metrics_period_s
    now = time.monotonic()
    next_tick = now
    next_metrics = now + min(0.2, metrics_period_s)  # show up in `teleop status` quickly
    while not stop.is_set():
        now = time.monotonic()
        if period_s is not None and now >= next_tick:
            with node.lock:
                service.tick(now)
            next_tick += period_s
            if next_tick < now - period_s:  # fell behind by more than a period: skip, not burst
                node.metrics.inc("tick.overruns")
                next_tick = now + period_s
        if now >= next_metrics:
            with node.lock:
                values = service.metrics_values()
            node.publish_metrics(values)
            next_metrics = now + metrics_period_s
        wake = next_metrics if period_s is None else min(next_tick, next_metrics)
        delay = wake - time.monotonic()
        if delay > 0:
            stop.wait(delay)
            # Oversleep only: a late tick after a long tick is the service's own doing.
            if period_s is not None and time.monotonic() - wake > TICK_STALL_S \
                    and not stop.is_set():
                node.metrics.inc("tick.stalls")


def service_argparser(service: str, description: str) -> argparse.ArgumentParser:
    """The command-line options every service accepts."""
    p = argparse.ArgumentParser(prog=f"teleop run {service}", description=description)
    p.add_argument("--config", "-c", help="TOML config file (a stack file or this service's)")
    p.add_argument("--set", "-s", action="append", default=[], metavar="PATH=VALUE",
                   help="override a config field, e.g. --set zenoh.mode=client (repeatable)")
    p.add_argument("--rig", help="rig name: keys live under teleop/<rig>/ (default sim)")
    p.add_argument("--mode", choices=("peer", "client", "router"), help="zenoh mode")
    p.add_argument("--connect", action="append", default=[], metavar="ENDPOINT",
                   help="zenoh endpoint to connect to, e.g. tcp/127.0.0.1:7447 (repeatable)")
    p.add_argument("--listen", action="append", default=[], metavar="ENDPOINT",
                   help="zenoh endpoint to listen on (repeatable)")
    p.add_argument("--log-level", choices=("debug", "info", "warning", "error"))
    p.add_argument("--print-config", action="store_true",
                   help="print the effective config (defaults, file, env, flags) as JSON and exit")
    return p


def config_from_args(service: str, args: argparse.Namespace) -> ServiceConfig:
    """Load the service's config from ``--config``, env and the CLI flags (highest)."""
    overrides = list(args.set)
    if args.rig:
        overrides.append(f"rig={args.rig!r}".replace("'", '"'))
    if args.mode:
        overrides.append(f'zenoh.mode="{args.mode}"')
    if args.connect:
        overrides.append("zenoh.connect=" + _toml_list(args.connect))
    if args.listen:
        overrides.append("zenoh.listen=" + _toml_list(args.listen))
    if args.log_level:
        overrides.append(f'log_level="{args.log_level}"')
    return load_config(service, args.config, overrides)


def _toml_list(items: Sequence[str]) -> str:
    return "[" + ", ".join(f'"{i}"' for i in items) + "]"


def service_main(service_cls: type[Service], description: str,
                 argv: Sequence[str] | None = None,
                 extra_args: Callable[[argparse.ArgumentParser], None] | None = None) -> int:
    """Parse the command line, load the config and run ``service_cls``. Returns the exit code.

    ``extra_args(parser)`` may add service-specific flags; they are ignored by the loader
    unless the service maps them to ``--set`` overrides itself.
    """
    parser = service_argparser(service_cls.name, description)
    if extra_args is not None:
        extra_args(parser)
    args = parser.parse_args(argv)
    try:
        config = config_from_args(service_cls.name, args)
    except ConfigError as exc:
        print(f"teleop {service_cls.name}: {exc}", file=sys.stderr)
        return 2
    if args.print_config:
        print(config.model_dump_json(indent=2))
        return 0
    setup_logging(config.log_level)
    try:
        return run_service(service_cls, config)
    except ConfigError as exc:
        print(f"teleop {service_cls.name}: {exc}", file=sys.stderr)
        return 2
