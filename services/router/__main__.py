"""``teleop run router``: a Zenoh router (listen on tcp/0.0.0.0:7447 by default)."""

from __future__ import annotations

import sys
from collections.abc import Sequence

from common.runtime import service_main
from services.router.service import RouterService


def main(argv: Sequence[str] | None = None) -> int:
    return service_main(RouterService, "Zenoh router bridging the operator and robot networks",
                        argv)


if __name__ == "__main__":
    sys.exit(main())
