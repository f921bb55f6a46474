"""``teleop run capture``: glove + IMU capture (simulated operator, replay, or a device)."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from common.runtime import service_main
from services.capture.service import CaptureService


def _extra(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--task", help="simulated operator task (sets device.task)")
    parser.add_argument("--replay", metavar="FILE", help="replay a session file")


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    # Map the convenience flags onto --set overrides before the common parser sees them.
    pre = argparse.ArgumentParser(add_help=False)
    _extra(pre)
    known, rest = pre.parse_known_args(argv)
    if known.task:
        rest += ["--set", f'device.task="{known.task}"']
    if known.replay:
        rest += ["--set", 'backend="replay"', "--set", f'replay_file="{known.replay}"']
    return service_main(CaptureService, "Operator capture: glove and IMUs → operator/glove, "
                        "operator/imu", rest, _extra)


if __name__ == "__main__":
    sys.exit(main())
