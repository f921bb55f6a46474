"""Shared test helpers: free ports, unique rigs, service processes that are always reaped."""

from __future__ import annotations

import os
import subprocess
import sys
import time
import uuid
from collections.abc import Iterator, Sequence

import pytest

from common.transport.local import free_loopback_port as free_port  # noqa: F401 (tests use it)

os.environ.setdefault("MUJOCO_GL", "egl")


class Processes:
    """Starts processes for one test and kills whatever is left at the end."""

    def __init__(self) -> None:
        self.procs: list[subprocess.Popen] = []

    def start(self, args: Sequence[str], **kwargs) -> subprocess.Popen:
        proc = subprocess.Popen(list(args), stdout=kwargs.pop("stdout", subprocess.DEVNULL),
                                stderr=kwargs.pop("stderr", subprocess.PIPE), **kwargs)
        self.procs.append(proc)
        return proc

    def teleop(self, *args: str, **kwargs) -> subprocess.Popen:
        """``teleop …`` as a child process (through this interpreter)."""
        return self.start([sys.executable, "-m", "services.cli", *args], **kwargs)

    def close(self) -> None:
        for proc in self.procs:
            if proc.poll() is None:
                proc.terminate()
        deadline = time.monotonic() + 5
        for proc in self.procs:
            try:
                proc.wait(max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()


@pytest.fixture
def processes() -> Iterator[Processes]:
    p = Processes()
    yield p
    p.close()


@pytest.fixture
def rig() -> str:
    """A rig name no other test (or a running stack) uses."""
    return "t" + uuid.uuid4().hex[:10]


def wait_for(predicate, timeout_s: float, period_s: float = 0.05, what: str = "condition"):
    """Poll ``predicate`` until it returns a truthy value; fail the test after ``timeout_s``."""
    deadline = time.monotonic() + timeout_s
    while True:
        value = predicate()
        if value:
            return value
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout_s} s waiting for {what}")
        time.sleep(period_s)
