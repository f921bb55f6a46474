"""The router: a Zenoh session in router mode that bridges networks (no zenohd needed)."""

from __future__ import annotations

from common.runtime import Service


class RouterService(Service):
    """Routes between the peers and clients connected to it; declares liveliness and metrics."""

    name = "router"
