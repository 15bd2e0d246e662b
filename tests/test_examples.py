"""The worked examples of docs/examples/ run as printed: each checks its model, generates the
C, runs it in closed loop with its finite-time tau and with tau = 0, holds the claim its page
states, and draws the figure the page shows."""

from __future__ import annotations

import importlib
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent
WORKED = ROOT / "examples" / "worked"
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def _script(name: str, monkeypatch: pytest.MonkeyPatch) -> ModuleType:
    """The example as a module, with its folder on the path as when it runs as a script."""
    monkeypatch.syspath_prepend(str(WORKED))
    return importlib.import_module(name)


def _common_checks(result: object, out: Path, png: Path, name: str) -> None:
    assert result.report.ok, result.report  # type: ignore[attr-defined]
    assert result.ftc.ok and result.lsf.ok, (result.ftc.reason, result.lsf.reason)  # type: ignore[attr-defined]
    assert sorted(p.name for p in result.generated) == [f"{name}.{x}" for x in ("c", "cmake", "h", "mk")]  # type: ignore[attr-defined]
    assert all(p.parent == out / "generated" for p in result.generated)  # type: ignore[attr-defined]
    assert png.read_bytes().startswith(PNG_MAGIC) and png.stat().st_size > 20_000  # a drawn figure, not an empty one
    assert (ROOT / "docs" / "img" / "examples" / png.name).is_file()  # the page's copy is checked in


def test_msd_settles_sooner_than_linear(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    msd = _script("msd", monkeypatch)
    png = tmp_path / "msd.png"
    result = msd.main(tmp_path, png)
    _common_checks(result, tmp_path, png, "msd")
    from compare import settle_time

    ftc = settle_time(result.ftc.t, np.abs(result.ftc.y - result.ftc.r), msd.BAND)
    lsf = settle_time(result.lsf.t, np.abs(result.lsf.y - result.lsf.r), msd.BAND)
    assert ftc * msd.SPEEDUP <= lsf < np.inf, (ftc, lsf)
    assert result.ftc.r[-1] == pytest.approx(0.1) and abs(result.ftc.y[-1] - 0.1) < msd.BAND  # got there


def test_pendulum_tracks_ten_times_closer_than_linear(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    pendulum = _script("pendulum", monkeypatch)
    png = tmp_path / "pendulum.png"
    result = pendulum.main(tmp_path, png)
    _common_checks(result, tmp_path, png, "pendulum")
    ftc, lsf = pendulum.tail_error(result.ftc), pendulum.tail_error(result.lsf)
    assert ftc < pendulum.BOUND and ftc * pendulum.RATIO <= lsf, (ftc, lsf)
    header = (tmp_path / "generated" / "pendulum.h").read_text(encoding="utf-8")
    assert "pendulum_step_meas(pendulum_ctrl *c, const pendulum_real y[PENDULUM_M]" in header  # fed th, w only


def test_sea_on_encoders_lowers_the_ise(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    sea = _script("sea_encoders", monkeypatch)
    png = tmp_path / "sea_encoders.png"
    result = sea.main(tmp_path, png)
    _common_checks(result, tmp_path, png, "sea")
    e = np.abs(result.ftc.y - result.ftc.r)
    assert e[e.size // 2:].max() < sea.BOUND
    assert result.ftc.metrics["ise"] * sea.RATIO <= result.lsf.metrics["ise"]
    counts = result.ftc.measured[:, 0] / 1.534e-3  # the link angle the controller saw is whole counts
    assert np.allclose(counts, np.round(counts), atol=1e-6) and np.ptp(counts) > 100
