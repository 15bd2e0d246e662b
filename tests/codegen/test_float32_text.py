"""float32 literals are printed by ftcgen itself, the same under every NumPy (codegen.printer.float32_text)."""

from __future__ import annotations

import math
import struct

import pytest
from hypothesis import given, settings, strategies as st

from ftcgen.codegen.printer import float32_text


def _b32(v: float) -> float:
    return float(struct.unpack("<f", struct.pack("<f", v))[0])


@pytest.mark.parametrize("value, text", [
    (15909091000.0, "1.5909091e+10"),  # NumPy 1.24: 15909091000.0
    (31818182.0, "3.1818182e+07"), (123456789.0, "1.2345679e+08"), (1e6, "1e+06"), (999999.94, "999999.94"),
    (212272.73, "212272.73"), (0.1, "0.1"), (1.0, "1.0"), (100.0, "100.0"), (-123456.78, "-123456.78"),
    (1e-4, "1e-04"), (0.000100000005, "0.000100000005"), (-2.5e-5, "-2.5e-05"), (1e-45, "1e-45"),
    (3e38, "3e+38"), (0.0, "0.0"), (-0.0, "-0.0"),
])
def test_known_layouts(value: float, text: str) -> None:
    assert float32_text(_b32(value)) == text


@settings(max_examples=3000, deadline=None)
@given(bits=st.integers(0, 2**32 - 1))
def test_shortest_digits_that_read_back_as_the_same_float32(bits: int) -> None:
    v = float(struct.unpack("<f", struct.pack("<I", bits))[0])
    if not math.isfinite(v):
        return
    text = float32_text(v)
    assert _b32(float(text)) == v or (v == 0.0 and float(text) == 0.0)
    mantissa = text.lstrip("-").split("e")[0].replace(".", "").lstrip("0").rstrip("0") or "0"
    digits = len(mantissa)
    if digits > 1 and v != 0.0:  # no decimal with fewer significant digits reads back as v
        assert _b32(float(f"{v:.{digits - 2}e}")) != v
    positional = 1e-4 <= abs(v) < 1e6 or v == 0.0
    assert ("e" not in text) == positional, text
