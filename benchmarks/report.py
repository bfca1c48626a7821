"""The bench's report: the machine, each section's tables (in the order of
benchmarks.sections.SECTIONS), a note when other processes kept the cores busy, and the
targets met."""

from __future__ import annotations


def header(R: dict) -> None:
    m = R["machine"]
    print(f"\nnsctrl benchmarks ({R['config']['mode']}): {m['cpu']}, {m['cores']} cores, Python {m['python']},"
          f" numpy {m['numpy']}, pin {m['pin']}, mujoco {m['mujoco']}, casadi {m['casadi']}")
    print(f"  {m['cc']}; harness {' '.join(m['harness_cflags'])}; commit {m['git_commit']}; "
          "medians of repeated trials")


def summary(R: dict) -> None:
    m = R["machine"]
    busy = [x for x in (m.get("cpu_busy_at_start"), m.get("cpu_busy_at_end")) if x is not None]
    if busy and max(busy) > 0.1:
        print(f"\n  Note: other processes kept {100 * max(busy):.0f} % of the cores busy before or after "
              "the run: timings (the batch's first) may be inflated.")
    for label, targets in (("Targets", R.get("targets")), ("URDF targets", (R.get("panda") or {}).get("targets"))):
        if not targets:
            continue
        missed = [t.get("target") if label == "Targets" else t["what"] for t in targets if t["met"] is False]
        print(f"{label} met: {sum(t['met'] is True for t in targets)} of {len(targets)}"
              + ("" if not missed else "; missed: " + ", ".join(missed)))


def report(R: dict, sections) -> None:
    """Print the whole report of the sections that ran."""
    header(R)
    for section in sections:
        section.report(R)
    summary(R)
