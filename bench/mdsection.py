"""One benchmark's section of BENCHMARKS.md, between its own begin/end markers."""

from __future__ import annotations

from pathlib import Path


def put_section(path: Path, text: str, begin: str, end: str) -> None:
    """Replace the text between ``begin`` and ``end`` in ``path`` (markers included), or append it."""
    old = path.read_text(encoding="utf-8") if path.exists() else ""
    if begin in old and end in old:
        head, rest = old.split(begin, 1)
        new = head + text.rstrip("\n") + rest.split(end, 1)[1]
    else:
        new = old.rstrip("\n") + ("\n\n" if old else "") + text
    path.write_text(new, encoding="utf-8")
