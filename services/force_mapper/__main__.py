"""``teleop run force_mapper``: robot fingertip forces -> operator feedback forces (eq 9)."""

from __future__ import annotations

import sys
from collections.abc import Sequence

from common.runtime import service_main
from services.force_mapper.service import ForceMapperService


def main(argv: Sequence[str] | None = None) -> int:
    return service_main(ForceMapperService,
                        "Map robot fingertip forces to exoskeleton forces (eq 9)", argv)


if __name__ == "__main__":
    sys.exit(main())
