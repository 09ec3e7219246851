"""The simulated driver's command timeout (nodes/driver_timeout.py), by the plant's calls:
a tick every 2.5 ms that applies the held command unless the driver says 0 V, commands
taken between ticks. A stop of the plant process past the timeout gives exactly one 0 V
sample, in either order the executor may take the queue and the overdue tick; a silent
controller gives 0 V from the first tick past the timeout until the next command."""

from __future__ import annotations

import pytest

from arnnedvsc_ros.nodes.driver_timeout import DriverTimeout

MS = 1_000_000
H = 2.5 * MS
TIMEOUT = 50 * MS


class Plant:
    """The plant_simulator's calls on the driver (real time)."""

    def __init__(self) -> None:
        self.d = DriverTimeout(TIMEOUT)
        self.k, self.last_tick = 0, None
        self.zeros: list[int] = []  # the samples that got 0 V

    def command(self, now: int) -> None:
        self.d.note_stall(now, self.last_tick)
        self.d.received(now, self.k)

    def tick(self, now: int) -> None:
        self.d.note_stall(now, self.last_tick)
        self.last_tick = now
        zero, _ = self.d.zero_now(now, self.k)
        if zero:
            self.zeros.append(self.k)
        self.k += 1


def _steady(p: Plant, t0: int, n: int) -> int:
    """n periods, each a command 1 ms after its tick; the time after."""
    t = t0
    for _ in range(n):
        p.tick(t)
        p.command(t + MS)
        t += round(H)
    return t


@pytest.mark.parametrize("queue_first", [True, False])
def test_a_stopped_plant_gives_one_zero_sample_whatever_is_taken_first(queue_first):
    p = Plant()
    t = _steady(p, 0, 100)
    assert p.zeros == [0] and p.d.timeouts == 0  # before the first command: off, no timeout
    t += 400 * MS  # SIGSTOP for 0.4 s; the controller's commands wait in the queue
    if queue_first:
        p.command(t)
        p.tick(t + 10_000)
    else:
        p.tick(t)
        p.command(t + 10_000)
    k_zero = 100
    t = _steady(p, t + round(H), 50)
    assert p.zeros == [0, k_zero] and p.d.timeouts == 1
    assert p.d.spans == [[k_zero, k_zero + 1]] and not p.d.timed_out


def test_a_silent_controller_gives_zero_until_its_next_command():
    p = Plant()
    t = _steady(p, 0, 100)
    last_cmd = t - round(H) + MS
    # the controller stops: ticks go on, commands do not
    ticks = [t + j * round(H) for j in range(40)]
    for now in ticks:
        p.tick(now)
    t = ticks[-1] + round(H)
    # 0 V from the first tick more than 50 ms after the last command, to the last one
    first = 100 + next(j for j, now in enumerate(ticks) if now - last_cmd > TIMEOUT)
    assert first == 100 + 20  # the command at 1 ms into the last period: 20 periods = 50 ms
    assert [k for k in p.zeros if k > 0] == list(range(first, 140))
    assert p.d.timed_out and p.d.spans == [[first, -1]]
    p.command(t)  # the next command closes the stretch at the sample it acts on
    t = _steady(p, t + MS, 5)
    assert p.d.spans == [[first, 140]] and p.d.timeouts == 1 and not p.d.timed_out
    assert [k for k in p.zeros if k >= 140] == []


def test_a_slow_tick_without_a_stale_command_is_no_timeout():
    """A late tick alone (the commands kept coming) is not a driver timeout."""
    p = Plant()
    t = _steady(p, 0, 10)
    p.command(t + 30 * MS)
    p.command(t + 60 * MS)
    p.tick(t + 70 * MS)  # 70 ms since the last tick, 10 ms since the last command
    assert p.zeros == [0] and p.d.timeouts == 0
