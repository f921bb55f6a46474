"""Open the python-can bus the exoskeleton talks on: `virtual`, `udp_multicast` or `socketcan`."""

from __future__ import annotations

from typing import Literal

import can

CanInterface = Literal["virtual", "udp_multicast", "socketcan"]
CAN_INTERFACES: tuple[str, ...] = ("virtual", "udp_multicast", "socketcan")

#: Default channel per interface: a virtual bus name, an IPv4 multicast group, a netdev.
DEFAULT_CHANNEL: dict[str, str] = {
    "virtual": "exo",
    "udp_multicast": "239.74.163.2",
    "socketcan": "can0",
}


def open_bus(interface: str, channel: str | None = None, bitrate: int | None = None) -> can.BusABC:
    """Open a classic-CAN bus.

    Args:
        interface: `virtual` (one process), `udp_multicast` (between processes on one host;
            needs a multicast route, e.g. inside a network namespace, see common.can.netns),
            or `socketcan` (real hardware, e.g. `can0`).
        channel: bus name / multicast group / netdev; default from DEFAULT_CHANNEL.
        bitrate: socketcan only [bit/s]; None leaves the netdev's setting.

    Raises:
        ValueError: an unknown interface (the message lists the valid ones).
        can.CanInitializationError: the bus could not be opened (the message says why).
    """
    if interface not in CAN_INTERFACES:
        raise ValueError(f"unknown CAN interface {interface!r}; choose one of {CAN_INTERFACES}")
    channel = channel or DEFAULT_CHANNEL[interface]
    try:
        if interface == "udp_multicast":
            # Classic frames only: the DBC defines 8-byte frames.
            return can.Bus(interface="udp_multicast", channel=channel, fd=False)
        if interface == "socketcan":
            kwargs = {} if bitrate is None else {"bitrate": bitrate}
            return can.Bus(interface="socketcan", channel=channel, **kwargs)
        return can.Bus(interface="virtual", channel=channel, receive_own_messages=False)
    except (OSError, can.CanError) as exc:
        hint = {
            "udp_multicast": "the host needs a multicast route: run inside a network namespace "
            "whose loopback routes 224.0.0.0/4 (see common/can/netns.py)",
            "socketcan": "needs SocketCAN in the kernel (modprobe can_raw) and the interface "
            f"up: ip link set {channel} up type can bitrate 1000000",
            "virtual": "virtual buses only connect threads of one process",
        }[interface]
        raise can.CanInitializationError(
            f"cannot open CAN bus {interface}:{channel}: {exc}; {hint}"
        ) from exc
