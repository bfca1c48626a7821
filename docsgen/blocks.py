"""Marked blocks of markdown pages: find them, replace their text."""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

from . import PAGES

_BLOCK = re.compile(r"<!-- results:(?P<name>[a-z0-9-]+) -->(?P<body>.*?)<!-- /results:(?P=name) -->",
                    re.S)


@dataclass(frozen=True)
class Block:
    """One marked block: its page, name and text (between the markers)."""

    page: Path
    name: str
    text: str


def pages(root: Path) -> list[Path]:
    """The existing pages matching :data:`docsgen.PAGES`, each once, in order."""
    found = {p.resolve(): None for pattern in PAGES for p in sorted(root.glob(pattern)) if p.is_file()}
    return list(found)


def blocks(root: Path) -> list[Block]:
    """Every marked block of every page."""
    return [Block(page, m["name"], m["body"]) for page in pages(root)
            for m in _BLOCK.finditer(page.read_text())]


def fill(text: str, name: str, body: str) -> str:
    """``text`` with every block ``name`` holding ``body``: a table on lines of its own
    (``body`` with a newline either side), inline text as it is."""
    def repl(m: re.Match) -> str:
        old = m["body"]
        new = f"\n{body.strip()}\n" if old.startswith("\n") else body.strip()
        return f"<!-- results:{name} -->{new}<!-- /results:{name} -->"

    return re.sub(rf"<!-- results:{re.escape(name)} -->(?P<body>.*?)<!-- /results:{re.escape(name)} -->",
                  repl, text, flags=re.S)
