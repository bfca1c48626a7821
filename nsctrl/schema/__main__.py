"""``python -m nsctrl.schema [--check] [--out DIR]``: write (or check) the JSON Schemas of
robot, scenario and study files (:mod:`nsctrl.schema`)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from . import KINDS, dumps, generate, schema_path


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m nsctrl.schema", description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true",
                    help="exit 1 if a shipped schema differs from the generated one")
    ap.add_argument("--out", type=Path, default=None,
                    help="write the schemas here (default: nsctrl/schema/ of the package)")
    args = ap.parse_args(argv)
    stale = []
    for kind in KINDS:
        text = dumps(generate(kind))
        target = (args.out / f"{kind}.json") if args.out else schema_path(kind)
        if args.check:
            if not target.exists() or target.read_text() != text:
                stale.append(str(target))
            continue
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_text(text)
        print(f"{target}")
    if stale:
        print(f"python -m nsctrl.schema: stale: {', '.join(stale)}; run python -m nsctrl.schema",
              file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
