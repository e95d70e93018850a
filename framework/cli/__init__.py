"""The ``maneuver`` command line."""
