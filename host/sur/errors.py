"""The one error hierarchy of the host tools.

Library code raises these; ``sur.cli.main`` catches :class:`SurError` once, prints
``sur: message`` to stderr and exits with :attr:`SurError.exit_code`.
"""


class SurError(Exception):
    """Base of every expected failure. The message names the cause."""

    exit_code = 1


class UsageError(SurError):
    """Bad command-line input (bad option value, unknown algorithm, ...)."""

    exit_code = 2


class InputFileError(SurError):
    """A mission or targets file that cannot be used; the message names file and line."""

    exit_code = 3


class LinkError(SurError):
    """The serial port cannot be opened or the link failed."""

    exit_code = 4


class LinkTimeout(LinkError):
    """The robot did not answer in time (after the protocol's retries)."""

    exit_code = 5


class MissionRejected(SurError):
    """The robot answered with a MAV_MISSION_RESULT other than MAV_MISSION_ACCEPTED."""

    exit_code = 6

    def __init__(self, message, result_name=None, seq=None):
        super().__init__(message)
        self.result_name = result_name
        self.seq = seq


class CommandRejected(SurError):
    """The robot answered a COMMAND_LONG with a MAV_RESULT other than MAV_RESULT_ACCEPTED."""

    exit_code = 7

    def __init__(self, message, result=None):
        super().__init__(message)
        self.result = result  # the sur.command.CommandResult


class KeyFileError(SurError):
    """A signing key file that is missing, unreadable, empty, or would be overwritten."""

    exit_code = 8


class SigningError(SurError):
    """The robot did not take a signing key (or ignores us: a key is missing or wrong)."""

    exit_code = 9
