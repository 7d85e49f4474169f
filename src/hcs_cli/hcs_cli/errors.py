"""Exit codes a script can use, and the errors that carry them.

0 ok; 1 failed or refused (a rejected parameter, a refused mode, a service that did
not answer); 2 usage: a bad argument, an unknown topic, node, parameter, type or
executable. Each error prints as one line on stderr.
"""
from __future__ import annotations

OK = 0
FAILED = 1
USAGE = 2


class CliError(Exception):
    """One line for stderr and the exit code it ends with."""
    code = FAILED

    def __init__(self, message: str, code: int | None = None):
        super().__init__(message)
        if code is not None:
            self.code = code


class Failed(CliError):
    code = FAILED


class Usage(CliError):
    """A bad argument or an unknown name (topic, node, parameter, type, executable)."""
    code = USAGE
