"""Zenoh transport: sessions from config, typed pub/sub, liveliness, metrics, control calls."""

from common.transport.client import (
    alive_services,
    call_control,
    call_control_all,
    collect_metrics,
)
from common.transport.metrics import LatencyWindow, MetricsRegistry
from common.transport.node import Node
from common.transport.pubsub import Publisher, Subscriber, full_key
from common.transport.session import build_zenoh_config, close_session, open_session

__all__ = [
    "LatencyWindow", "MetricsRegistry", "Node", "Publisher", "Subscriber", "alive_services",
    "build_zenoh_config", "call_control", "call_control_all", "close_session", "collect_metrics",
    "full_key", "open_session",
]
