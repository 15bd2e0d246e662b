"""Write output files all-or-nothing: temp files first, then an atomic rename each."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import Mapping

from ftcgen.errors import InputError


def write_files(directory: Path, files: Mapping[str, str]) -> list[Path]:
    """Write every file of ``files`` into ``directory``; on failure nothing is left behind."""
    try:
        directory.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError("-o", f"cannot create output directory {directory}: {exc.strerror}") from None
    staged: list[tuple[str, Path]] = []
    try:
        for name, text in files.items():
            fd, tmp_name = tempfile.mkstemp(prefix=f".{name}.", suffix=".tmp", dir=directory)
            with os.fdopen(fd, "w", encoding="utf-8", newline="\n") as handle:
                handle.write(text)
            staged.append((name, Path(tmp_name)))
        for name, tmp in staged:
            os.replace(tmp, directory / name)
    except OSError as exc:
        for _, tmp in staged:
            tmp.unlink(missing_ok=True)
        raise InputError("-o", f"cannot write into {directory}: {exc.strerror}") from None
    return [directory / name for name in files]
