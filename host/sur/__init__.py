"""SUR IV host tools: mission planning, upload/download and telemetry over MAVLink 2.

The library API under the `sur` command never prints and never exits; it reports progress
through callbacks and failures through :class:`sur.errors.SurError` and its subclasses.
"""

__version__ = "0.1.0"
