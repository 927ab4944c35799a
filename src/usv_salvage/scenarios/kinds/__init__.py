"""Scenario kinds; importing this package registers every kind handler."""

from usv_salvage.scenarios.kinds import controller  # noqa: F401
