"""Errors that reach the user as one line."""

from __future__ import annotations


class TmemError(Exception):
    """Base of the errors the command line reports as a one-line message."""


class ConfigError(TmemError):
    """A configuration value is invalid: names the key, the value and what is valid."""

    def __init__(self, key: str, value, valid: str):
        self.key, self.value, self.valid = key, value, valid
        super().__init__(f"{key}={value!r}: {valid}")


class ConvergenceError(TmemError):
    """Newton-Raphson did not converge."""


class TmemWarning(UserWarning):
    """A questionable but runnable input; the command line prints it as one line."""
