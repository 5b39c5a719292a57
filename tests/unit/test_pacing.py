"""The pacer against a clock of the test's own: each point waits until (t - start) / speed, and its
statistics are what the steps' durations make them, exactly."""

import pytest

from wip_fmu.cosim.pacing import WAKE, Pacer, StopRequested


class Clock:
    """Wall time that passes only when the test says (work) or the pacer sleeps."""

    def __init__(self) -> None:
        self.now, self.slept = 0.0, 0.0

    def __call__(self) -> float:
        return self.now

    def sleep(self, seconds: float) -> None:
        seconds = max(seconds, 1e-5)  # a sleep(0) yields: time passes all the same
        self.now += seconds
        self.slept += seconds


def paced(work: list[float], step: float = 0.1, speed: float = 1.0, **options) -> tuple[Pacer, Clock]:
    clock = Clock()
    pacer = Pacer(speed, clock=clock, sleep=clock.sleep, **options)
    pacer.begin(0.0, step)
    for k, seconds in enumerate(work):
        clock.now += seconds  # the step's own work
        pacer((k + 1) * step)
    return pacer, clock


def test_steps_faster_than_the_clock_end_each_at_its_due_time():
    pacer, clock = paced([0.03] * 10)
    assert clock.now == pytest.approx(1.0, abs=1e-5)  # ten steps of 0.1 s end at 1 s of wall time
    stats = pacer.statistics()
    assert stats["points"] == 10 and stats["late"] == 0 and stats["max_lateness"] == 0.0
    assert stats["mean_slack"] == pytest.approx(0.07, abs=1e-5) and stats["p99_lateness"] == 0.0


def test_at_twice_the_speed_the_run_takes_half_the_time():
    _, clock = paced([0.01] * 10, speed=2.0)
    assert clock.now == pytest.approx(0.5, abs=1e-5)


def test_steps_slower_than_the_clock_are_late_by_what_they_overran_and_it_says_so_once():
    told = []
    pacer, clock = paced([0.15] * 10, behind=lambda t, lateness: told.append((t, lateness)))
    assert clock.slept == 0.0 and clock.now == pytest.approx(1.5)  # no wait: never early
    stats = pacer.statistics()
    assert stats["late"] == 10 and stats["max_lateness"] == pytest.approx(0.5)
    assert stats["p99_lateness"] == pytest.approx(0.5, abs=2e-5)  # the histogram's bin
    # late by 0.05 s more at each point: more than a step of wall time (0.1 s) first at the third
    assert told == [(pytest.approx(0.3), pytest.approx(0.15))]


def test_a_stop_request_ends_the_run_at_the_point_it_is_seen():
    clock = Clock()
    pacer = Pacer(1.0, clock=clock, sleep=clock.sleep, stop=lambda: "stopped by SIGINT" if clock.now >= 0.25 else None)
    pacer.begin(0.0, 0.1)
    with pytest.raises(StopRequested) as stop:
        for k in range(10):
            clock.now += 0.01
            pacer((k + 1) * 0.1)
    # asked at 0.25 s of wall time, while the point 0.3 was awaited: that wait ends at once
    assert stop.value.reason == "stopped by SIGINT" and stop.value.time == pytest.approx(0.3)
    assert clock.now < 0.25 + WAKE + 1e-9


def test_a_long_wait_ends_within_a_wake_of_a_stop_request():
    """At speed 1e-6 a 0.1 s step is due 27 hours later: a Ctrl-C noted meanwhile ends the wait
    within WAKE of wall time, not at the due time."""
    clock = Clock()
    pacer = Pacer(1e-6, clock=clock, sleep=clock.sleep, stop=lambda: "stopped by SIGINT" if clock.now >= 7.0 else None)
    pacer.begin(0.0, 0.1)
    with pytest.raises(StopRequested):
        pacer(0.1)
    assert 7.0 <= clock.now <= 7.0 + WAKE + 1e-9


def test_the_lateness_statistics_keep_the_tail_past_the_histogram():
    """Points 3 s and 5 s late: the largest and the 99th percentile are those, not the histogram's
    last bin (1 s)."""
    pacer, _ = paced([3.1, 2.1], step=0.1)
    stats = pacer.statistics()
    assert stats["late"] == 2 and stats["max_lateness"] == pytest.approx(5.0)
    assert stats["p99_lateness"] == pytest.approx(5.0) and pacer.quantile(0.5) == pytest.approx(3.0)
