"""``teleop run exoskeleton_driver``: operator feedback forces -> the exoskeleton over CAN."""

from __future__ import annotations

import sys
from collections.abc import Sequence

from common.runtime import service_main
from services.exoskeleton_driver.service import ExoskeletonDriverService


def main(argv: Sequence[str] | None = None) -> int:
    return service_main(ExoskeletonDriverService,
                        "Drive the hand exoskeleton over CAN (DBC: common/can/exoskeleton.dbc)",
                        argv)


if __name__ == "__main__":
    sys.exit(main())
