"""Stand-ins for the zenoh objects a publisher or subscriber touches, for tests without a
network: the test calls the subscriber's callback itself and reads what was put."""

from __future__ import annotations


class FakePayload:
    """``zenoh.ZBytes``: only ``to_bytes``."""

    def __init__(self, data: bytes) -> None:
        self._data = data

    def to_bytes(self) -> bytes:
        return self._data


class FakeSample:
    """``zenoh.Sample``: a payload and the key it arrived on."""

    def __init__(self, data: bytes, key_expr: str = "teleop/x/k") -> None:
        self.payload = FakePayload(data)
        self.key_expr = key_expr


class FakePublisher:
    """``zenoh.Publisher``: keeps every payload put."""

    def __init__(self) -> None:
        self.sent: list[bytes] = []

    def put(self, payload: bytes) -> None:
        self.sent.append(payload)


class FakeSession:
    """``zenoh.Session``: keeps the last publisher declared and the last subscriber callback."""

    def declare_publisher(self, key: str) -> FakePublisher:
        self.pub = FakePublisher()
        return self.pub

    def declare_subscriber(self, key: str, callback) -> FakeSession:
        self.callback = callback
        return self

    def undeclare(self) -> None:
        pass
