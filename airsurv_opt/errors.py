"""Errors that the CLI turns into a one-line message and exit status 2."""

from __future__ import annotations


class InstanceError(ValueError):
    """Invalid problem data: the message names the file, line and field."""


class ParameterError(ValueError):
    """Invalid solver or run parameter: the message names the parameter."""
