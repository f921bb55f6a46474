"""``teleop run arm_mapper``: three IMUs -> slave-arm joint targets (eq 5–8)."""

from __future__ import annotations

import sys
from collections.abc import Sequence

from common.runtime import service_main
from services.arm_mapper.service import ArmMapperService


def main(argv: Sequence[str] | None = None) -> int:
    return service_main(ArmMapperService,
                        "Map the operator's arm IMUs to robot arm joint targets (eq 5-8)", argv)


if __name__ == "__main__":
    sys.exit(main())
