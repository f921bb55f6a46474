"""The exoskeleton_driver service."""
