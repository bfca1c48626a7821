"""What the joint-limit term costs (issue 17: <= 5 % of the closed loop's period), run by
``python -m benchmarks.limits`` and by ``make bench`` (section (l)).

* The Panda's pose laws, PID (31) and observer (32), each generated alone with and without
  the term (:mod:`benchmarks.law_variants`, variant ``without_limits``: dU_L/dq = 0 and the
  integrator gate 1), compiled alike and timed in C in interleaved rounds (CPU time of the
  thread, medians): the term's cost per period is the difference.
* The closed loop's period: ``simulate`` of panda-limits with that controller (CPU time
  of the calling thread per period, medians of interleaved rounds), the term included.

The ratio is the term's cost over the period, target <= 5 %.
"""

from __future__ import annotations

import statistics
import time
from dataclasses import replace

from benchmarks import law_variants
from benchmarks.common import script_main


def period_us(kind: str, rounds: int, duration: float) -> float:
    """CPU time per period of ``simulate`` of panda-limits, us, median of rounds."""
    from nsctrl import load_scenario, simulate

    sc = replace(load_scenario("panda-limits", controller=kind), duration=duration,
                 record_every=100)  # the loop itself: results assembled for 1 period in 100
    simulate(sc)  # compile and warm
    ts = []
    for _ in range(rounds):
        t0 = time.thread_time()
        simulate(sc)
        ts.append(time.thread_time() - t0)
    return statistics.median(ts) / sc.n_periods * 1e6


def run(quick: bool) -> dict:
    rounds, calls, dur = (3, 40000, 0.5) if quick else (9, 200000, 2.0)
    laws = law_variants.measure(["pid_pose", "nso_pose"], ["current", "without_limits"], rounds,
                                calls)
    out = []
    for kind in ("pid", "nso"):
        with_ns, without_ns = laws[f"{kind}_pose", "current"][0], laws[f"{kind}_pose", "without_limits"][0]
        per = period_us(kind, rounds, dur)
        out.append({"controller": kind, "law_ns": with_ns, "law_without_ns": without_ns,
                    "term_ns": with_ns - without_ns, "period_us": per,
                    "share": (with_ns - without_ns) * 1e-3 / per})
    return {"rounds": rounds, "calls": calls, "laws": out}


def report(R: dict) -> None:
    print(f"(l) the joint-limit term (docs/interpretation.md section 7): the Panda's pose laws in C "
          f"with and without it ({R['rounds']} interleaved rounds, medians, CPU time), against "
          "the closed loop's period (simulate of panda-limits, CPU time per period)")
    for r in R["laws"]:
        print(f"    {r['controller']}: law {r['law_ns']:.0f} ns with the term, "
              f"{r['law_without_ns']:.0f} ns without: {r['term_ns']:+.0f} ns; period "
              f"{r['period_us']:.2f} us: the term is {100 * r['share']:.1f} % of it (target <= 5 %)")


def main(argv=None) -> int:
    return script_main("python -m benchmarks.limits", __doc__, run, report, argv)


if __name__ == "__main__":
    raise SystemExit(main())
