"""Shared helpers of the tests in tests/firmware/ (not a test module itself)."""

from __future__ import annotations

import os
import shutil
from pathlib import Path
from typing import Sequence

import pytest

from ftcgen.firmware import toolchain
from ftcgen.codegen.cunit import CUnit
from ftcgen.model import Model
from ftcgen.firmware.host import Generated, generate_system
from ftcgen.pipeline import load_model

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = [ROOT / "sea.yaml", *sorted((ROOT / "examples").glob("*.yaml"))]
SCALARS = ("float", "double")
CROSS = ("arm-none-eabi-gcc", "arm-none-eabi-size", "arm-none-eabi-nm")
QEMU = (*CROSS, "qemu-system-arm")
# Template branches the examples do not reach: an external reference, a reference in t, and
# with the SEA (whose examples run spow: libm, trig: exact) the other three of spow libm|fast
# x trig exact|recurrence, so every scalar x spow x trig configuration is built and analysed.
FAST, RECURRENCE = "controller.spow=fast", "controller.trig=recurrence"
FAST16 = "controller.spow=fast16"
# sea.yaml is encoder-only with difference, pendulum_drive.yaml with levant: also sea with levant
# and the full-state sea.
LEVANT = ("sensors.estimator=levant", "sensors.cutoff_hz=null", "sensors.lipschitz={q_l: 1000, q_m: 10000}")
FULL_STATE = "sensors=null"
INTEGRAL, OBSERVER = "controller.disturbance=integral", "controller.disturbance=observer"  # docs/disturbance.md
# The drive features (docs/c-api.md, drive features), both on: the slew limit and the following-error trip.
DRIVE = ("controller.u_rate_limit=20", "controller.following_error={limit: 0.05, time: 0.02}")
IMPLICIT = "controller.discretisation=implicit"  # the law's v from the fixed-count solve (docs/implicit.md)
COUNTS = "sensors.counts_per_unit={q_l: 651.8986469044033, q_m: 1303.7972938088067}"  # integer encoders
VARIANTS = [(ROOT / "examples" / "flexible_joint.yaml", ("reference=external",)),
            (ROOT / "examples" / "flexible_joint.yaml", ("reference=0.1*t**2 + sin(3*t)",)),
            (ROOT / "sea.yaml", (FAST,)),
            (ROOT / "sea.yaml", (RECURRENCE,)),
            (ROOT / "sea.yaml", (FAST, RECURRENCE)),
            (ROOT / "sea.yaml", (FAST16, RECURRENCE)),
            (ROOT / "sea.yaml", (*LEVANT, FAST)),
            (ROOT / "sea.yaml", (FULL_STATE,)),
            (ROOT / "sea.yaml", (INTEGRAL,)),
            (ROOT / "sea.yaml", (OBSERVER, FAST)),
            (ROOT / "sea.yaml", DRIVE),
            (ROOT / "sea.yaml", (IMPLICIT,)),
            (ROOT / "sea.yaml", (IMPLICIT, FAST)),
            (ROOT / "sea.yaml", (COUNTS,)),
            (ROOT / "sea.yaml", (*LEVANT, COUNTS))]

CONFIGS = [(path, scalar, ()) for path in EXAMPLES for scalar in SCALARS] + \
          [(path, scalar, ov) for path, ov in VARIANTS for scalar in SCALARS]


def config_id(path: Path, scalar: str, overrides: Sequence[str] = ()) -> str:
    tags = {"reference=external": "-external", FAST: "-fastpow", FAST16: "-fastpow16", RECURRENCE: "-recurrence",
            LEVANT[0]: "-levant", LEVANT[1]: "", LEVANT[2]: "", FULL_STATE: "-full_state",
            INTEGRAL: "-integral", OBSERVER: "-observer",
            DRIVE[0]: "-drive", DRIVE[1]: "",
            IMPLICIT: "-implicit", COUNTS: "-counts"}
    tag = "".join(tags.get(o, "-ref_t") for o in overrides)
    return f"{path.stem}{tag}-{scalar}"


CONFIG_IDS = [config_id(*c) for c in CONFIGS]


def need(tools: Sequence[str], newlib: bool = False) -> None:
    """Skip naming the Debian packages when tools are missing; under CI=true, fail."""
    missing = toolchain.missing_packages(tools, newlib)
    if missing:
        message = "missing Debian package(s): " + " ".join(missing)
        if os.environ.get("CI") == "true":
            pytest.fail(message)
        pytest.skip(message)


def host_cc() -> str:
    cc = os.environ.get("CC", "gcc")
    if shutil.which(cc) is None:
        need(("gcc",))
    return cc


_cache: dict[tuple[str, str, tuple[str, ...]], Generated] = {}


def generated(path: Path, scalar: str, overrides: Sequence[str], base: Path) -> Generated:
    """One configuration emitted under ``base``, once per session."""
    key = (str(path), scalar, tuple(overrides))
    if key not in _cache:
        _cache[key] = generate_system(load_model(path, overrides), scalar, base / config_id(path, scalar, overrides))
    return _cache[key]


def sources(path: Path, scalar: str, overrides: Sequence[str], base: Path) -> tuple[Model, CUnit, Path]:
    """(model as emitted, unit, .c path) of :func:`generated`."""
    g = generated(path, scalar, overrides, base)
    return g.model, g.unit, g.c_file
