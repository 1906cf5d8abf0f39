"""Errors that the command line reports as one line and a non-zero exit."""


class EnumjamError(Exception):
    """A user-facing error: bad input, a missing or corrupt file. Printed as one line by the CLI."""
