"""The torque loop's core kept awake (nsctrl/csrc/awake.c, nsctrl.franka.loop.core_awake).

What is checked through the kernel's own view of the process (/proc/self/task): while an
``awake()`` runs, the calling thread is pinned to one core, and exactly one new thread of
the process exists, on that core, with the SCHED_IDLE policy; after ``stop()`` the thread
is gone and the caller's CPU mask is what it was. Timing (what it is for) is measured by
``python -m benchmarks.franka``, not here.
"""

from __future__ import annotations

import os
import threading
import time
from pathlib import Path

import pytest

from nsctrl.franka import loop
from nsctrl.franka.table import franka_from_dict
from nsctrl.model import Robot
from nsctrl.spec import ConfigError

SCHED_IDLE = 5  # Linux's policy number (sched.h), field 41 of /proc/<pid>/task/<tid>/stat


def tasks() -> dict[int, tuple[int, int]]:
    """Every thread of this process: tid -> (the core it last ran on, its policy)."""
    out = {}
    for d in Path("/proc/self/task").iterdir():
        try:
            stat = (d / "stat").read_text()
        except FileNotFoundError:  # a thread that ended meanwhile
            continue
        fields = stat[stat.rindex(")") + 2:].split()  # after the command name, field 3 on
        out[int(d.name)] = (int(fields[39 - 3]), int(fields[41 - 3]))
    return out


def spinner(before: dict) -> dict:
    """The threads started since ``before``, waiting up to 2 s for the spinner to run."""
    for _ in range(200):
        new = {t: v for t, v in tasks().items() if t not in before}
        if new and all(policy == SCHED_IDLE for _, policy in new.values()):
            return new
        time.sleep(0.01)
    return new


@pytest.fixture(scope="module")
def lib():
    return Robot.fr3().lib


def test_awake_pins_the_caller_and_spins_at_sched_idle_on_its_core(lib):
    mask, before = os.sched_getaffinity(0), tasks()
    a = lib.awake()
    try:
        assert a.running and a.cpu in mask
        assert os.sched_getaffinity(0) == {a.cpu}  # the calling thread, pinned
        new = spinner(before)
        assert len(new) == 1, new
        (cpu, policy), = new.values()
        assert policy == SCHED_IDLE and cpu == a.cpu
    finally:
        a.stop()
    assert not a.running and os.sched_getaffinity(0) == mask
    assert set(tasks()) <= set(before)  # the spinner has ended
    a.stop()  # idempotent
    assert os.sched_getaffinity(0) == mask


def test_the_pin_belongs_to_the_calling_thread(lib):
    """Another thread's awake() pins that thread, not the main one; its stop() (or its
    object's end) restores that thread's mask."""
    mask, seen = os.sched_getaffinity(0), {}

    def other():
        a = lib.awake()
        seen["inside"], seen["cpu"] = os.sched_getaffinity(0), a.cpu
        del a  # dealloc stops it
        seen["after"] = os.sched_getaffinity(0)

    t = threading.Thread(target=other)
    t.start()
    t.join(10)
    assert seen["inside"] == {seen["cpu"]} and seen["after"] == mask
    assert os.sched_getaffinity(0) == mask


def test_core_awake_context(lib):
    mask = os.sched_getaffinity(0)
    with loop.core_awake(lib, True) as line:
        assert line.startswith("cpu ") and os.sched_getaffinity(0) == {int(line.split()[1])}
    assert os.sched_getaffinity(0) == mask
    with loop.core_awake(lib, False) as line:
        assert line == "off" and os.sched_getaffinity(0) == mask
    # an exception inside ends the spinner too
    before = tasks()
    with pytest.raises(RuntimeError):
        with loop.core_awake(lib, True):
            raise RuntimeError("a reflex")
    assert os.sched_getaffinity(0) == mask and set(tasks()) <= set(before)


def test_a_refusal_is_reported_not_raised():
    class Refusing:
        def awake(self):
            raise OSError("awake(): pthread_create failed: Resource temporarily unavailable")

    with loop.core_awake(Refusing(), True) as line:
        assert line == ("not available (awake(): pthread_create failed: Resource temporarily "
                        "unavailable)")


def test_keep_core_awake_is_a_boolean():
    assert franka_from_dict({}, "s.toml", 7, 10.0).keep_core_awake is True
    assert franka_from_dict({"keep_core_awake": False}, "s.toml", 7, 10.0).keep_core_awake is False
    with pytest.raises(ConfigError) as e:
        franka_from_dict({"keep_core_awake": "yes"}, "s.toml", 7, 10.0)
    assert "s.toml" in str(e.value) and "franka.keep_core_awake" in str(e.value)
    assert "yes" in str(e.value) and "must be true or false" in str(e.value)
