"""Errors of the hand mappers; each message names the field and how to fix it."""


class MappingConfigError(ValueError):
    """A mapping file or robot model does not fit together (names the field, lists valid values)."""
