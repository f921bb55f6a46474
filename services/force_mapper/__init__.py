"""The force_mapper service."""
