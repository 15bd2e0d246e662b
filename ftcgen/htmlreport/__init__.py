"""`ftcgen report FILE --html OUT.html`: everything about one model on one self-contained page.

The page holds the model (equations as MathML, rendered by the browser), the derived
generators x*_i and u*, the design check (pole maps, ZOH radius against rate, the pole
table), a nominal closed-loop run (and the file's perturbed one), the Cortex-M4F
figures of ``ftcgen report`` and the C API with a main loop. Figures are PNGs inlined
as ``data:`` URIs; a Content-Security-Policy forbids every network request.

Modules: :mod:`.sections` (data of each section), :mod:`.mathml`, :mod:`.figures`,
:mod:`.firmware_table`, :mod:`.page` (Jinja2, ``templates/report.html.jinja``).
"""

from __future__ import annotations

from ftcgen.htmlreport.page import build_page, html_report_command, write_html_report

__all__ = ["build_page", "html_report_command", "write_html_report"]
