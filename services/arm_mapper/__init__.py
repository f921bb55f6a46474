"""The arm_mapper service."""
