"""The loopback mesh that ``teleop up`` uses: peer-to-peer Zenoh, no router.

Each service listens on its own loopback port and connects to the others' ports; Zenoh
retries connections in the background, so services can start in any order and a
restarted one rejoins. Tools (``teleop status``, ``teleop echo``, benchmarks) connect to
all the ports and listen on none.
"""

from __future__ import annotations

import socket

LOCAL_HOST = "127.0.0.1"
LOCAL_BASE_PORT = 7450
#: service name -> its loopback port offset; new services take the next free offset
LOCAL_SERVICES: tuple[str, ...] = (
    "router", "capture", "hand_mapper", "arm_mapper", "exoskeleton_driver",
    "force_mapper", "robot_driver",
)


def local_endpoint(service: str, base_port: int = LOCAL_BASE_PORT) -> str:
    """The loopback endpoint ``service`` listens on in the local mesh."""
    try:
        index = LOCAL_SERVICES.index(service)
    except ValueError:
        raise ValueError(f"{service!r} has no local-mesh port; "
                         f"services: {LOCAL_SERVICES}") from None
    return f"tcp/{LOCAL_HOST}:{base_port + index}"


def local_mesh(service: str | None,
               base_port: int = LOCAL_BASE_PORT) -> tuple[list[str], list[str]]:
    """``(listen, connect)`` of ``service`` in the mesh (None: a tool, which listens on none)."""
    all_eps = [local_endpoint(s, base_port) for s in LOCAL_SERVICES]
    if service is None or service not in LOCAL_SERVICES:
        return [], all_eps
    mine = local_endpoint(service, base_port)
    return [mine], [ep for ep in all_eps if ep != mine]


def free_loopback_port() -> int:
    """A TCP port free on loopback now (for tests and benchmarks; another program may take it
    before it is used)."""
    with socket.socket() as s:
        s.bind((LOCAL_HOST, 0))
        return s.getsockname()[1]


def free_loopback_ports(count: int = len(LOCAL_SERVICES)) -> int:
    """The first of ``count`` consecutive loopback ports free now (a mesh's ``base_port``).

    Best effort, like :func:`free_loopback_port`.
    """
    for _ in range(100):
        base = free_loopback_port()
        if base + count >= 65000:
            continue
        try:
            for port in range(base, base + count):
                with socket.socket() as t:
                    t.bind((LOCAL_HOST, port))
        except OSError:
            continue
        return base
    raise RuntimeError("no free block of loopback ports found")
