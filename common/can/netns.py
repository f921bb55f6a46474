"""A throw-away network namespace whose loopback carries IPv4 multicast (for udp_multicast CAN).

python-can's `udp_multicast` bus joins an IPv4 group; on a host whose only multicast route
leaves through a real NIC that would leak frames onto the LAN. Inside a fresh namespace with
`lo` up and `224.0.0.0/4 dev lo`, frames stay on the loopback and every process started in
the namespace (`ip netns exec NAME ...`) shares one CAN bus — and one loopback for Zenoh.
"""

from __future__ import annotations

import shutil
import subprocess
import uuid
from collections.abc import Sequence


class NetnsUnavailableError(RuntimeError):
    """Network namespaces cannot be created here (no `ip`, not root, or a sandbox forbids it)."""


def _ip(*args: str) -> None:
    proc = subprocess.run(["ip", *args], capture_output=True, text=True, timeout=10)
    if proc.returncode != 0:
        raise NetnsUnavailableError(f"`ip {' '.join(args)}` failed: {proc.stderr.strip()}")


class MulticastNetns:
    """Context manager: create a namespace with a multicast-capable loopback, delete it on exit."""

    def __init__(self, prefix: str = "dexteleop") -> None:
        self.name = f"{prefix}-{uuid.uuid4().hex[:8]}"
        self._created = False

    def __enter__(self) -> MulticastNetns:
        if shutil.which("ip") is None:
            raise NetnsUnavailableError("the `ip` tool (iproute2) is not installed")
        _ip("netns", "add", self.name)
        self._created = True
        try:
            _ip("-n", self.name, "link", "set", "lo", "up")
            _ip("-n", self.name, "route", "add", "224.0.0.0/4", "dev", "lo")
        except NetnsUnavailableError:
            self.close()
            raise
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        """Delete the namespace (idempotent)."""
        if self._created:
            subprocess.run(["ip", "netns", "del", self.name], capture_output=True, timeout=10)
            self._created = False

    def wrap(self, argv: Sequence[str]) -> list[str]:
        """The command line that runs argv inside this namespace (same PID: `ip` execs)."""
        return ["ip", "netns", "exec", self.name, *argv]


def netns_unavailable_reason() -> str | None:
    """None when a multicast namespace can be made here; otherwise why not (for pytest.skip)."""
    try:
        with MulticastNetns(prefix="dexteleop-probe"):
            return None
    except NetnsUnavailableError as exc:
        return f"network namespaces unavailable ({exc}); udp_multicast CAN needs one"
    except (OSError, subprocess.SubprocessError) as exc:
        return f"network namespaces unavailable ({exc})"
