"""Review findings on common/_fastpath.c, as tests (the helper's ASan/UBSan review).

Each test failed on the code it was written against (now fixed in common/_fastpath.c).
"""

from __future__ import annotations

import subprocess
import sys
import textwrap
import threading
from pathlib import Path

import pytest

from common import messages as m
from common.fastpath import compiled
from common.transport.metrics import MetricsRegistry
from common.transport.pubsub import Subscriber
from tests.fake_zenoh import FakeSample, FakeSession

REPO = Path(__file__).resolve().parents[2]
needs_compiled = pytest.mark.skipif(compiled is None, reason="common._fastpath is not built")


# --------------------------------------------------------------- objects used before __init__

# Codec, Sender and Receiver have tp_new = PyType_GenericNew, so Python can make one without
# running __init__; their methods then call through NULL pointers (c->fallback_decode,
# c->cls, s->msg_type / s->key, rc->decode). Window checks for it ("used before __init__").
_UNINITIALISED = {
    "codec-decode": "f.Codec.__new__(f.Codec).decode(b'')",
    "codec-decode-accepted": "f.Codec.__new__(f.Codec).decode(b'\\x81\\xa1v\\x00')",
    "sender-put": "f.Sender.__new__(f.Sender).put(object())",
    "receiver-call": "f.Receiver.__new__(f.Receiver)(S())",
    "window-record": "f.Window.__new__(f.Window).record(1.0)",  # the one that is guarded
}


@needs_compiled
@pytest.mark.parametrize("call", list(_UNINITIALISED.values()), ids=list(_UNINITIALISED))
def test_an_object_used_before_init_raises_instead_of_crashing(call):
    code = textwrap.dedent(f"""
        from common import _fastpath as f
        class P:
            def to_bytes(self):
                return b'\\x80'
        class S:
            payload = P()
        try:
            {call}
        except Exception as exc:
            print('raised', type(exc).__name__)
        else:
            print('returned')
        """)
    proc = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 0, (proc.returncode, proc.stderr[-2000:])
    assert proc.stdout.startswith("raised"), proc.stdout


# ------------------------------------------------- the exception being handled, as in Python


def _failing(msg) -> None:
    raise RuntimeError("handler bug")


def _handled_during(method: str, payload: bytes) -> list[tuple[str, bool]]:
    """For the C and the Python path: is the exception passed to ``sub.<method>`` also the
    exception being handled (``sys.exc_info()``) while that method runs?"""
    out = []
    for path in ("c", "py"):
        session = FakeSession()
        sub = Subscriber(session, "teleop/x/k", m.ImuSample, _failing, MetricsRegistry(), "k",
                         threading.Lock())
        seen: list[bool] = []

        def spy(exc, *args, seen=seen):
            seen.append(sys.exc_info()[1] is exc)

        setattr(sub, method, spy)
        callback = (session.callback if path == "c"
                    else lambda sample, sub=sub: Subscriber._on_sample(sub, sample))
        callback(FakeSample(payload))
        assert len(seen) == 1
        out.append((path, seen[0]))
    assert type(session.callback) is compiled.Receiver or compiled is None
    return out


@needs_compiled
def test_handler_failed_runs_while_the_handler_exception_is_handled_as_in_python():
    # Python: _handler_failed(exc) runs inside ``except Exception as exc`` (sys.exc_info() is
    # exc; an exception it raises chains to exc as __context__). The Receiver fetches the
    # exception first (report(), PyErr_Fetch), so nothing is being handled.
    payload = m.ImuSample().stamped(1, 1_000).encode()
    assert _handled_during("_handler_failed", payload) == [("c", True), ("py", True)]


@needs_compiled
def test_rejected_runs_while_the_message_error_is_handled_as_in_python():
    assert _handled_during("_rejected", b"\x00garbage") == [("c", True), ("py", True)]


@needs_compiled
def test_an_exception_raised_by_handler_failed_chains_to_the_handler_exception():
    contexts = []
    for path in ("c", "py"):
        session = FakeSession()
        sub = Subscriber(session, "teleop/x/k", m.ImuSample, _failing, MetricsRegistry(), "k",
                         None)

        def broken(exc):
            raise KeyError("metrics broke")

        sub._handler_failed = broken
        callback = (session.callback if path == "c"
                    else lambda sample, sub=sub: Subscriber._on_sample(sub, sample))
        with pytest.raises(KeyError) as info:
            callback(FakeSample(m.ImuSample().stamped(1, 1_000).encode()))
        contexts.append((path, type(info.value.__context__).__name__))
    assert contexts == [("c", "RuntimeError"), ("py", "RuntimeError")]
