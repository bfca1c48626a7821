"""``python -m docsgen [--check]``: write (or check) the generated blocks of the docs."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .blocks import blocks, fill
from .compare import differences
from .registry import TABLES
from .studies import refresh

ROOT = Path(__file__).resolve().parents[1]


def generate(names) -> dict[str, str]:
    """{name: fresh text} of the blocks ``names``."""
    return {name: TABLES[name]() for name in names}


def problems(root: Path = ROOT) -> list[str]:
    """What differs between the committed blocks and a fresh run (empty: nothing)."""
    found = blocks(root)
    out = [f"{b.page.relative_to(root)}: unknown block {b.name!r}" for b in found if b.name not in TABLES]
    out += [f"block {name!r} appears on no page of docsgen.PAGES" for name in TABLES
            if name not in {b.name for b in found}]
    fresh = generate({b.name for b in found if b.name in TABLES})
    for b in found:
        if b.name in fresh:
            diff = differences(b.text, fresh[b.name])
            if diff:
                out.append(f"{b.page.relative_to(root)}: block {b.name!r} differs from a fresh run "
                           "(make docs-results):\n" + "\n".join(diff))
    return out


def write(root: Path = ROOT) -> list[Path]:
    """Rewrite every known block with a fresh run; the pages changed."""
    found = blocks(root)
    fresh = generate({b.name for b in found if b.name in TABLES})
    changed = []
    for page in dict.fromkeys(b.page for b in found):
        text = page.read_text()
        new = text
        for name, body in fresh.items():
            new = fill(new, name, body)
        if new != text:
            page.write_text(new)
            changed.append(page)
    return changed


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m docsgen", description=__doc__)
    ap.add_argument("--check", action="store_true", help="compare instead of writing; exit 1 if they differ")
    ap.add_argument("--studies", action="store_true",
                    help="first run the shipped studies anew (minutes) and replace their committed "
                         "tables (docs/data) and figures (docs/img)")
    args = ap.parse_args(argv)
    if args.studies and args.check:
        ap.error("--studies writes; it cannot be combined with --check")
    if args.studies:
        for path in refresh():
            print(f"wrote {path.relative_to(ROOT)}", file=sys.stderr)
    if args.check:
        bad = problems()
        print("\n".join(bad) if bad else "the docs' measured results equal a fresh run", file=sys.stderr)
        return 1 if bad else 0
    for page in write():
        print(f"wrote {page.relative_to(ROOT)}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
