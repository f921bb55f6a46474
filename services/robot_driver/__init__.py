"""The robot_driver service."""
