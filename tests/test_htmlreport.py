"""`ftcgen report FILE --html OUT`: one self-contained page, checked as text and in a real browser.

The page is built once through the CLI (firmware included when the Cortex-M4F tools are
there, else the section says so; about 30 s) for a model whose description is hostile HTML; headless
Chromium (Debian's `chromium`, installed by .ci/run) then loads it from file://, and a
script in the page marks <body> once every <img> has decoded.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from conftest import ROOT
from ftcgen.cli import main
from ftcgen.firmware import toolchain
from ftcgen.htmlreport import build_page
from ftcgen.htmlreport.firmware_table import firmware_section
from ftcgen.htmlreport.sections import c_api
from ftcgen.pipeline import load_model

HOSTILE = "</title><script>window.pwned = 1</script><img src=\"http://192.0.2.1/x.png\" onerror=\"alert(1)\"> & co"
FIGURES = 3  # pole maps, ZOH radius against rate, closed loop
BROWSER_FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                 "--disable-background-networking", "--disable-component-update", "--disable-sync",
                 "--enable-logging=stderr", "--v=0"]


@pytest.fixture(scope="module")
def hostile_model(tmp_path_factory: pytest.TempPathFactory) -> Path:
    text = (ROOT / "examples" / "double_integrator.yaml").read_text()
    text = re.sub(r"^description: .*$", "description: '" + HOSTILE.replace("'", "''") + "'", text, flags=re.M)
    # a reference with a 0.1 s period: the firmware report's worst case traces one period (100 ticks)
    text = re.sub(r"^reference: .*$", "reference: 0.5*sin(20*pi_*t)", text, flags=re.M)
    text = text.replace("parameters: {m: 1.0}", "parameters: {m: 1.0, pi_: 3.141592653589793}")
    path = tmp_path_factory.mktemp("model") / "hostile.yaml"
    path.write_text(text)
    return path


@pytest.fixture(scope="module")
def page(hostile_model: Path, tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, str]:
    out = tmp_path_factory.mktemp("html") / "report.html"
    assert main(["report", str(hostile_model), "--html", str(out)]) == 0
    return out, out.read_text(encoding="utf-8")


def _browser() -> str:
    exe = shutil.which("chromium") or shutil.which("chromium-browser")
    if exe is None:
        if os.environ.get("CI") == "true":
            pytest.fail("chromium is not installed (apt-get install -y chromium; .ci/run installs it)")
        pytest.skip("chromium is not installed (apt-get install -y chromium)")
    return exe


def _run_browser(page: Path, profile: Path, *extra: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([_browser(), *BROWSER_FLAGS, f"--user-data-dir={profile}", *extra, page.as_uri()],
                          capture_output=True, text=True, timeout=180)


def _body(dom: str) -> str:
    match = re.search(r"<body[^>]*>", dom)
    assert match, dom[:500]
    return match.group(0)


def test_page_is_self_contained(page: tuple[Path, str]) -> None:
    _, html = page
    assert "Content-Security-Policy" in html and "default-src 'none'" in html
    sources = re.findall(r"<img [^>]*src=\"([^\"]*)\"", html)
    assert len(sources) == FIGURES and all(s.startswith("data:image/png;base64,") for s in sources)
    assert not re.search(r"(src|href)=\"(https?:)?//", html)
    assert "<link" not in html and "<script src" not in html and "@import" not in html
    assert "mathjax" not in html.lower()


def test_user_text_is_escaped(page: tuple[Path, str]) -> None:
    _, html = page
    assert HOSTILE not in html and "<script>window.pwned" not in html
    assert "&lt;/title&gt;&lt;script&gt;window.pwned = 1&lt;/script&gt;" in html
    assert html.count("<script>") == 1  # only the page's own


def test_page_has_every_section(page: tuple[Path, str], hostile_model: Path) -> None:
    _, html = page
    for anchor in ("model", "generators", "design", "simulation", "firmware", "api"):
        assert f'<section id="{anchor}">' in html
    assert html.count("<math") >= 2 + 3  # two equations, the reference, x*_1, x*_2, u*
    assert "<msubsup><mi>x</mi><mn>2</mn><mo>*</mo></msubsup>" in html and "<msup><mi>u</mi><mo>*</mo></msup>" in html
    assert "ZOH spectral radius at rate_hz" in html and "&zeta;" in html
    assert len(re.findall(r"<td class=\"num\">-?\d[^<]*</td><td class=\"num\">[\d.]+</td><td class=\"num\">[01]\.\d{3}",
                          html)) == 2  # one row per pole: pole, wn, zeta
    assert "overshoot_pct" in html and "settling_time" in html
    # The example's units: on the states, the input, the parameters and the metrics' header.
    assert "x1 (m), x2 (m/s)" in html and "u (N)" in html and "<td class=\"num\">1 kg</td>" in html
    assert "ise (m^2 s)" in html and "u_peak (N)" in html
    for function in ("double_integrator_init", "double_integrator_set_params", "double_integrator_step",
                     "double_integrator_step_ref", "double_integrator_reference"):
        assert f"{function}(" in html
    assert "double_integrator_step(&amp;ctrl, x, &amp;u)" in html  # the main loop, escaped in <pre>
    if toolchain.missing_packages():
        assert "Not measured: the Cortex-M4F toolchain or QEMU is not installed" in html
    else:
        for row in ("flash, linked with libm and libgcc (B)", "RAM per instance", "stack of double_integrator_step",
                    "instructions per step, median (one reference period", "instructions per step, worst case",
                    "µs per step at 168 MHz", "% of the 1 ms tick"):
            assert row in html
        assert re.search(r"worst case \(that period and adversarial inputs\)</th><td class=\"num\">\d+</td>"
                         r"<td class=\"num\">\d+</td>", html)


def test_page_renders_in_chromium(page: tuple[Path, str], tmp_path: Path) -> None:
    path, _ = page
    for attempt in range(3):  # a loaded machine can end the virtual-time budget before the load event
        done = _run_browser(path, tmp_path / f"profile-dom-{attempt}", "--virtual-time-budget=10000", "--dump-dom")
        assert done.returncode == 0, done.stderr[-2000:]
        body = _body(done.stdout)
        if "data-ready" in body:
            break
    assert f'data-images-total="{FIGURES}"' in body and f'data-images-decoded="{FIGURES}"' in body, body
    assert 'data-ready="yes"' in body and "data-js-errors" not in body
    console = [line for line in done.stderr.splitlines() if ":CONSOLE" in line or "Uncaught" in line]
    assert console == []
    assert "window.pwned" not in done.stdout.split("<body", 1)[0] + _body(done.stdout)
    shot = tmp_path / "page.png"
    done = _run_browser(path, tmp_path / "profile-shot", "--window-size=1200,3000", f"--screenshot={shot}")
    assert done.returncode == 0 and shot.is_file(), done.stderr[-2000:]
    from matplotlib import image

    pixels = image.imread(str(shot))[..., :3]
    assert pixels.shape[:2] == (3000, 1200)
    assert float(pixels.std()) > 0.05  # not blank
    rows = pixels.reshape(-1, 3)[:: 97]
    assert len(np.unique(np.round(rows * 255).astype(int), axis=0)) > 50  # text, figures, colours


def test_browser_check_sees_a_script_error(tmp_path: Path) -> None:
    """The markers of the test above do detect a broken page (negative control)."""
    broken = tmp_path / "broken.html"
    broken.write_text("<!DOCTYPE html><html><body><script>window.addEventListener('error', function () {"
                      "document.body.setAttribute('data-js-errors', '1'); }); nosuchfunction();</script></body></html>")
    done = _run_browser(broken, tmp_path / "profile", "--virtual-time-budget=2000", "--dump-dom")
    assert 'data-js-errors="1"' in _body(done.stdout)
    assert any("Uncaught" in line for line in done.stderr.splitlines())


def test_firmware_section_says_when_the_tools_are_missing(monkeypatch: pytest.MonkeyPatch) -> None:
    def missing(*args: object, **kwargs: object) -> None:
        raise toolchain.ToolMissing(["gcc-arm-none-eabi", "qemu-system-arm"])

    monkeypatch.setattr(toolchain, "require", missing)
    section = firmware_section(load_model(ROOT / "sea.yaml"))
    assert section["rows"] == []
    assert section["notes"] == ["Not measured: the Cortex-M4F toolchain or QEMU is not installed "
                                "(apt-get install -y gcc-arm-none-eabi qemu-system-arm)."]


def test_page_without_firmware_and_with_overrides() -> None:
    source, sets = ROOT / "examples" / "double_integrator.yaml", ["simulation.input_bias=0.1"]
    html, context = build_page(load_model(source, sets), source, sets, firmware=False)
    assert context["overrides"] == ["simulation.input_bias=0.1"]
    assert "--set simulation.input_bias=0.1" in html
    assert context["firmware"]["notes"] == ["Not measured (firmware=False)."]
    # a perturbed simulation: section: the page shows the nominal run and the file's run
    assert [row[0] for row in context["simulation"]["metrics"]] == ["nominal", "as in the file"]
    assert "input bias 0.1" in html
    assert len(context["generators"]["rows"]) == 3  # x*_1, x*_2, u*


def test_c_api_lists_every_prototype_of_the_header() -> None:
    header = (ROOT / "generated" / "sea.h").read_text()
    declared = set(re.findall(r"\b(sea_\w+)\(", header))
    blocks = c_api(header, "sea")
    assert {re.search(r"\b(sea_\w+)\(", b).group(1) for b in blocks} == declared  # type: ignore[union-attr]
    assert all(b.rstrip().endswith(";") for b in blocks)


def test_bad_targets_and_bad_models_are_one_line_and_write_nothing(tmp_path: Path,
                                                                  capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["report", str(ROOT / "sea.yaml"), "--html", str(tmp_path / "missing" / "r.html")]) == 2
    assert "--html: directory" in capsys.readouterr().err
    (tmp_path / "dir.html").mkdir()
    assert main(["report", str(ROOT / "sea.yaml"), "--html", str(tmp_path / "dir.html")]) == 2
    assert "only a regular file is ever replaced" in capsys.readouterr().err
    assert main(["report", str(ROOT / "sea.yaml"), "--html", str(tmp_path / "r.html"), "--clock-mhz", "0"]) == 2
    assert "--clock-mhz: must be a clock in (0, 10000) MHz, got 0" in capsys.readouterr().err
    bad = tmp_path / "bad.yaml"
    bad.write_text((ROOT / "sea.yaml").read_text().replace("tau: -0.1", "tau: -0.3"))
    assert main(["report", str(bad), "--html", str(tmp_path / "r.html")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "controller.tau: must be in" in err
    assert not (tmp_path / "r.html").exists()


def _first_in_body(html: str) -> str:
    body = html[html.index("<body"):]
    return body[body.index(">") + 1:].lstrip().split("\n", 1)[0]


def test_the_closed_loop_verdict_comes_first(page: tuple[Path, str]) -> None:
    _, html = page
    first = _first_in_body(html)
    assert first.startswith('<p id="run-verdict" class="banner ok">closed-loop verdict: nominal: ok (tail |e| ')
    assert ".ok { color: #0b7a31;" in html


def _biased(tmp_path: Path) -> Path:
    """A bias the finite-time law cannot hold off (no integrator): the file's run ends 7 % of the step short."""
    model = tmp_path / "biased.yaml"
    model.write_text((ROOT / "examples" / "double_integrator.yaml").read_text()
                     .replace("  duration: 5.0", "  duration: 5.0\n  input_bias: 5"))
    return model


def test_a_run_that_is_not_ok_is_red_and_first(tmp_path: Path) -> None:
    biased = _biased(tmp_path)
    html, context = build_page(load_model(biased), biased, firmware=False)  # the firmware section is not what this checks
    assert context["run_verdict"]["ok"] is False
    first = _first_in_body(html)
    assert first.startswith('<p id="run-verdict" class="banner bad">closed-loop verdict: nominal: ok (')
    assert "; as in the file: offset (tail |e| " in first and ".bad { color: #b3261e;" in html
    assert re.search(r"<td class=\"num\">as in the file</td><td class=\"num\">offset</td>", html)
    assert re.search(r"<td class=\"num\">nominal</td><td class=\"num\">ok</td>", html)


def test_the_text_report_starts_with_the_verdict_and_fails_unless_ok(tmp_path: Path,
                                                                     capsys: pytest.CaptureFixture[str]) -> None:
    """What `ftcgen report FILE` prints around the firmware's markdown (measured in tests/firmware)."""
    from ftcgen.cli import _print_with_verdict
    from ftcgen.errors import CheckFailed
    from ftcgen.pipeline import load_model

    with pytest.raises(CheckFailed) as failed:
        _print_with_verdict(load_model(_biased(tmp_path)), "# the report", "biased.yaml")
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith("closed-loop verdict: offset (tail |e| ") and out[1] == "# the report"
    assert failed.value.line().startswith("report: verdict offset: tail |e| ")
    assert _print_with_verdict(load_model(ROOT / "examples" / "double_integrator.yaml"), "# ok", "di.yaml") == 0
    assert capsys.readouterr().out.startswith("closed-loop verdict: ok (tail |e| ")
