"""The error every bad launch file, attribute or launch argument raises."""

from __future__ import annotations

from lss_core.errors import InputError


class LaunchFileError(InputError):
    """A launch file (or a launch argument) that cannot be used: names the file, the field and the value."""
