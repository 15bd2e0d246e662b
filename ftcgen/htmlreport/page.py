"""Assemble the sections and render ``templates/report.html.jinja`` (autoescaped; the template only loops)."""

from __future__ import annotations

import base64
import os
import re
from pathlib import Path
from typing import Any, Sequence

import jinja2
from markupsafe import Markup

from ftcgen.util.resources import template_dir
from ftcgen.util.writer import check_target, commit_files
from ftcgen.errors import MAX_SOURCE_CHARS, InputError, clean
from ftcgen.htmlreport import sections
from ftcgen.htmlreport.firmware_table import clock as firmware_clock, firmware_section
from ftcgen.model import Model
from ftcgen.pipeline import emit
from ftcgen.version import __version__

TEMPLATE = "report.html.jinja"


def data_uri(png: bytes | None) -> str | None:
    """A PNG as a ``data:`` URI (the page loads nothing from anywhere)."""
    return None if png is None else "data:image/png;base64," + base64.b64encode(png).decode("ascii")


def _environment() -> jinja2.Environment:
    return jinja2.Environment(loader=jinja2.FileSystemLoader(str(template_dir())), autoescape=True,
                              undefined=jinja2.StrictUndefined, trim_blocks=True, lstrip_blocks=True)


def _require_matplotlib() -> None:
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        raise InputError("--html", "needs matplotlib: pip install 'ftcgen[plot]'") from None


def build_page(model: Model, source: str | Path, overrides: Sequence[str] = (), firmware: bool = True,
               clock_mhz: float | None = None) -> tuple[str, dict[str, Any]]:
    """(HTML text, the context it was rendered from) for ``model``, read from the file ``source``.

    ``overrides``: the ``--set`` items already applied to ``model``, shown on the page.
    ``firmware=False`` leaves out the Cortex-M4F measurements (the slowest part).
    """
    _require_matplotlib()
    emission = emit(model)
    system, files = emission.system, dict(emission.files)
    design = sections.design_section(model)
    simulation = sections.simulation_section(model)
    fw = firmware_section(model, clock_mhz, enabled=firmware)
    images = {"poles": data_uri(design.pop("pole_png")), "radius": data_uri(design.pop("radius_png")),
              "simulation": data_uri(simulation.pop("png"))}
    context: dict[str, Any] = {
        "title": f"{model.name}: ftcgen report",
        "name": model.name,
        "description": model.description,
        "source": display_path(source),
        "overrides": list(overrides),
        "generated": f"ftcgen {__version__}",
        "verdict": sections.stability_badge(design["ok"]),
        "run_verdict": sections.verdict_banner(simulation["judgements"], simulation["problems"]),
        "model": sections.model_section(model),
        "generators": sections.generator_section(system),
        "design": design,
        "simulation": simulation,
        "firmware": fw,
        "api": sections.api_section(model, files),
        "images": {key: [uri] if uri else [] for key, uri in images.items()},
        "script": Markup(PAGE_SCRIPT),
    }
    return unicode_safe(_environment().get_template(TEMPLATE).render(context)), context


_SURROGATE = re.compile("[\ud800-\udfff]")


def unicode_safe(text: str) -> str:
    """``text`` with every lone surrogate written as a visible ``\\ud800`` escape.

    A YAML double-quoted string may hold one (``"\\ud800"``) and a file name's undecodable
    bytes become them (surrogateescape); UTF-8 cannot encode them, so the page shows
    the escape instead. Every other character is kept (the page is UTF-8).
    """
    return _SURROGATE.sub(lambda m: f"\\u{ord(m.group()):04x}", text)


def display_path(path: str | Path) -> str:
    """A file name as the page shows it: undecodable bytes as ``\\xff`` (not as surrogates)."""
    return os.fsencode(path).decode("utf-8", "backslashreplace")


# Sets data-images-decoded / data-images-total on <body> once every <img> has loaded with a
# nonzero size, and data-js-errors on any script error: what the browser test reads. It runs on
# the window's load event (which waits for every image, and which headless Chromium's virtual
# time budget waits for) and reads img.complete synchronously: img.decode() resolves off the
# main thread and was seen to miss the budget.
PAGE_SCRIPT = """
(function () {
  var body = document.body, errors = 0;
  window.addEventListener("error", function () { errors += 1; body.setAttribute("data-js-errors", String(errors)); });
  var images = Array.prototype.slice.call(document.images);
  body.setAttribute("data-images-total", String(images.length));
  window.addEventListener("load", function () {
    var decoded = images.filter(function (img) { return img.complete && img.naturalWidth > 0; }).length;
    body.setAttribute("data-images-decoded", String(decoded));
    body.setAttribute("data-ready", decoded === images.length ? "yes" : "broken");
  });
})();
"""


def write_html_report(model: Model, source: str | Path, out: str | Path, overrides: Sequence[str] = (),
                      firmware: bool = True, clock_mhz: float | None = None) -> tuple[Path, dict[str, Any]]:
    """Build the page and write it to ``out`` (the atomic writer: staged and renamed into place)."""
    out = Path(out)
    check_target(out, "--html")
    firmware_clock(clock_mhz)  # a bad --clock-mhz before any work
    text, context = build_page(model, source, overrides, firmware, clock_mhz)
    commit_files({out: text}, "--html")
    return out, context


def html_report_command(model: Model, source: Path, out: Path,
                        clock_mhz: float | None = None) -> tuple[str, dict[str, Any]]:
    """``ftcgen report FILE --html OUT``: write the page of ``model`` (read from ``source``); the lines to
    print (the path, the closed-loop verdict and any firmware problem) and the verdict banner (``ok``,
    ``text``: exit 1 unless ok)."""
    path, context = write_html_report(model, source, out, clock_mhz=clock_mhz)
    lines = [clean(display_path(path), MAX_SOURCE_CHARS), context["run_verdict"]["text"]]  # printable, encodable
    lines += [f"note: firmware section: {note}" for note in context["firmware"]["notes"]]
    return "\n".join(lines), context["run_verdict"]
