"""``teleop run robot_driver``: the robot (MuJoCo simulation by default) behind the safety layer."""

from __future__ import annotations

import sys
from collections.abc import Sequence

from common.runtime import service_main
from services.robot_driver.service import RobotDriverService


def main(argv: Sequence[str] | None = None) -> int:
    return service_main(RobotDriverService,
                        "Robot driver: targets -> limits, rate limits, watchdog -> robot", argv)


if __name__ == "__main__":
    sys.exit(main())
