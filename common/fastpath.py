"""The compiled hot path of every message hop (``common/_fastpath.c``), or None without it.

Every published and received message crosses the same few steps: encode, stamp and put on
one side; decode, validate, count, time and hand over on the other. Written in Python they
cost several times what the Zenoh hop itself does, so they exist a second time in C:

- ``Codec``: a message class's msgpack codec, configured from its specs (common.messages);
- ``Sender``: ``Publisher.put``; ``Receiver``: ``Subscriber._on_sample``;
- ``Window``: the ring of :class:`~common.transport.metrics.LatencyWindow`.

The Python code is the reference and stays in use wherever the compiled part does not take a
value as it is: a payload it does not accept goes to the Python decoder, which decides
every rejection; hooks, conflation and failures go to the Python methods. So the two can
only differ in speed, and tests hold them to the same results.

Installing builds the extension with the machine's C compiler; without one the install still
succeeds and everything runs in Python (``compiled`` is None). ``DEXTELEOP_PURE_PYTHON=1``
chooses Python on purpose, e.g. to compare the two.
"""

from __future__ import annotations

import os
import warnings
from pathlib import Path
from types import ModuleType

compiled: ModuleType | None
try:
    from common import _fastpath as compiled
except ImportError:  # installed without a C compiler
    compiled = None
if os.environ.get("DEXTELEOP_PURE_PYTHON") == "1":
    compiled = None


def _source_is_newer(module: ModuleType) -> bool:
    """True in a checkout whose ``_fastpath.c`` changed after the extension was built."""
    built = Path(module.__file__ or "")
    source = built.with_name("_fastpath.c")
    return built.is_file() and source.is_file() and source.stat().st_mtime > built.stat().st_mtime


if compiled is not None and _source_is_newer(compiled):
    # an editable install builds the extension once: a pull or an edit of the C needs a rebuild
    warnings.warn("common/_fastpath.c is newer than the built extension: rebuild it with "
                  "`bash scripts/setup.sh` (or `.venv/bin/pip install -e .`)", stacklevel=1)

__all__ = ["compiled"]
