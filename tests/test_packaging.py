"""The wheel carries every data file installed code reads, and finds it there.

Built with pip (hatchling, as pyproject.toml says), unpacked into a temporary
folder and imported from there, not from the checkout: what a user gets.
"""

from __future__ import annotations

import os
import subprocess
import sys
import zipfile
from pathlib import Path

from conftest import ROOT


def test_wheel_ships_and_finds_templates_harness_and_misra_doc(tmp_path: Path) -> None:
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--quiet", "--no-deps", "-w", str(tmp_path), str(ROOT)],
                   check=True, capture_output=True)
    (wheel,) = tmp_path.glob("ftcgen-*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    for needed in ("ftcgen/templates/controller.c.jinja", "ftcgen/firmware_harness/startup.c",
                   "ftcgen/docs/misra.md", "ftcgen/util/resources.py", "ftcgen/templates/report.html.jinja",
                   "ftcgen/frontend/model.schema.json"):
        assert needed in names, f"{needed} missing from {wheel.name}"
    site = tmp_path / "site"
    zipfile.ZipFile(wheel).extractall(site)
    probe = ("import ftcgen.util.resources as r, sys; "
             "print(r.template_dir()); print(r.firmware_dir()); print(r.misra_doc())")
    env = {k: v for k, v in os.environ.items() if k != "FTCGEN_FIRMWARE_DIR"}
    env["PYTHONPATH"] = str(site)
    out = subprocess.run([sys.executable, "-c", probe], check=True, capture_output=True, text=True,
                         cwd=tmp_path, env=env).stdout.split()
    assert len(out) == 3
    for path in out:
        assert Path(path).resolve().is_relative_to(site.resolve()), f"{path} read from outside the installed wheel"
        assert Path(path).exists()
