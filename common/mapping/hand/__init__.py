"""Hand motion mapping: hybrid (eq 1-4), direct_joint, direct_cartesian — one interface.

    from common.mapping.hand import create_mapper
    mapper = create_mapper("casia", mode="hybrid")     # or a path to a mapping TOML
    result = mapper.map(keypoints_m, human_q_rad)       # (21, 3) wrist frame, (20,) or None
    result.q_rad                                        # mapper.joint_names order
"""

from common.mapping.hand.config import HandMappingConfig, load_mapping
from common.mapping.hand.errors import MappingConfigError
from common.mapping.hand.mapper import (
    HandMapper,
    MapperCounters,
    MapResult,
    available_modes,
    create_mapper,
)

__all__ = [
    "HandMapper",
    "HandMappingConfig",
    "MapResult",
    "MapperCounters",
    "MappingConfigError",
    "available_modes",
    "create_mapper",
    "load_mapping",
]
