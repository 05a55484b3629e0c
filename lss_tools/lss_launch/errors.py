"""The errors of the launch runner: a bad launch file, attribute or launch argument, and a bad substitution."""

from __future__ import annotations

from lss_core.errors import InputError


class LaunchFileError(InputError):
    """A launch file (or a launch argument) that cannot be used: names the file, the field and the value."""


class SubstitutionError(ValueError):
    """A malformed substitution string or a substitution that cannot be performed."""
