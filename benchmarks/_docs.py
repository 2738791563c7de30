"""Replace a generated section of a Markdown file between two marker comments."""

from __future__ import annotations

import re

from ssffao.io import atomic_write_text


def replace_section(path, begin: str, end: str, text: str) -> None:
    """Replace everything from ``begin`` to ``end`` (both included) in ``path`` by
    ``text`` (which carries the markers itself), atomically; a file without the markers
    is an error naming them."""
    with open(path, encoding="utf-8") as f:
        doc = f.read()
    pattern = re.escape(begin) + ".*?" + re.escape(end)
    if not re.search(pattern, doc, flags=re.S):
        raise SystemExit(f"{path} has no {begin} ... {end} section")
    atomic_write_text(path, re.sub(pattern, lambda _: text, doc, flags=re.S))
