"""Every measured result the docs state about a shipped scenario is generated from a run
(docsgen: blocks between ``<!-- results:NAME -->`` markers on the pages of docsgen.PAGES)
and equals a fresh run to its printed digits (docsgen.compare states the tolerances and
their reasons: one unit of the last printed digit; rounding-level values < 1e-11 to their
order; one-digit integers exactly)."""

from __future__ import annotations

from pathlib import Path

import docsgen.__main__ as cli
from docsgen import registry, tables
from docsgen.blocks import blocks, fill
from docsgen.compare import differences, number_ok

REPO = Path(__file__).resolve().parents[1]


def test_the_docs_blocks_equal_a_fresh_run():
    bad = cli.problems(REPO)
    assert not bad, "\n".join(bad)


def test_every_block_is_on_a_page():
    names = {b.name for b in blocks(REPO)}
    assert names == set(registry.TABLES)


def test_a_changed_result_is_caught():
    """The PID's peak deviation doubled, a settling time 1 % off, a final error 10 %
    off, a rounding-level error 100 times larger, a different joint: each is a difference."""
    fresh = tables.SCENARIO_TABLES["paper-metrics"]()
    for old, new in [("15.3 mm", "30.6 mm"), ("4.76 /", "4.81 /"), ("3.2e-6 m", "3.5e-6 m")]:
        assert old in fresh
        assert differences(fresh.replace(old, new, 1), fresh), (old, new)
    panda = tables.SCENARIO_TABLES["panda-metrics"]()
    assert differences(panda, panda.replace("9.4e-14 m", "9.4e-12 m", 1))  # committed, fresh
    assert differences(panda.replace("joint 4,", "joint 5,", 1), panda)
    assert differences(panda.replace("| no |", "| yes |", 1), panda)
    assert not differences(fresh, fresh)


def test_tolerance_of_the_printed_digits():
    assert number_ok("4.76", "4.77") and not number_ok("4.76", "4.78")  # one unit: a rounding flip
    assert number_ok("3.2e-6", "3.3e-6") and not number_ok("3.2e-6", "3.4e-6")
    assert number_ok("141", "142") and not number_ok("141", "143")
    assert number_ok("9.4e-14", "3.0e-13") and not number_ok("9.4e-14", "1.0e-12")  # its order
    assert not number_ok("4", "3.95") and number_ok("0", "0")  # labels and counts: equal


def test_fill_replaces_tables_and_inline_blocks():
    text = ("a\n<!-- results:x -->\n| old |\n<!-- /results:x -->\nb <!-- results:y -->1 mm"
            "<!-- /results:y --> c")
    got = fill(fill(text, "x", "| new |"), "y", "2 mm")
    assert got == ("a\n<!-- results:x -->\n| new |\n<!-- /results:x -->\nb <!-- results:y -->2 mm"
                   "<!-- /results:y --> c")
