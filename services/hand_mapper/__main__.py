"""``teleop run hand_mapper``: glove (or hand keypoints) -> robot hand joint targets (eq 1–4)."""

from __future__ import annotations

import sys
from collections.abc import Sequence

from common.runtime import service_main
from services.hand_mapper.service import HandMapperService


def main(argv: Sequence[str] | None = None) -> int:
    return service_main(HandMapperService,
                        "Map the operator's hand (glove or keypoints) to robot hand joint "
                        "targets (eq 1-4)", argv)


if __name__ == "__main__":
    sys.exit(main())
