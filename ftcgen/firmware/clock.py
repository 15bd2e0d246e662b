"""The core clock that turns instruction counts into time: its default and the check of ``--clock-mhz``.

Light on purpose: the CLI reads the default for its help text without importing the firmware tools.
"""

from __future__ import annotations

from ftcgen.errors import InputError

DEFAULT_CLOCK_MHZ = 168.0  # STM32F4-class Cortex-M4F


def checked_clock(clock_mhz: float | None) -> float:
    """``--clock-mhz``, checked, or the default."""
    value = DEFAULT_CLOCK_MHZ if clock_mhz is None else float(clock_mhz)
    if not 0.0 < value < 1e4:  # NaN fails too
        raise InputError("--clock-mhz", f"must be a clock in (0, 10000) MHz, got {value:g}")
    return value
