"""The hand_mapper service."""
