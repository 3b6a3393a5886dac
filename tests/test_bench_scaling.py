"""The scaling benchmark's N-worker model (`jaxplan.bench.scaling`): it replays one worker's run exactly, charges
each worker its start-up once, and never beats the longest task."""

import pytest

from jaxplan.bench.scaling import extrapolate, startup_s


def test_one_core_replays_the_one_worker_run():
    tasks = [9.0, 3.0, 4.0, 2.5, 3.0]
    assert extrapolate(1.5, tasks, 1) == pytest.approx(1.5 + sum(tasks))


def test_each_worker_pays_its_start_up_once():
    tasks = [5.0, 1.0, 1.0, 1.0]  # the first task carries 4 s of start-up
    assert startup_s(tasks) == pytest.approx(4.0)
    # Two workers: each starts up (4 s) and runs two 1-s tasks.
    assert extrapolate(0.0, tasks, 2) == pytest.approx(6.0)
    # More cores than tasks: one start-up and one task.
    assert extrapolate(0.0, tasks, 8) == pytest.approx(5.0)


def test_the_longest_task_bounds_the_wall_time():
    tasks = [1.0, 1.0, 20.0, 1.0, 1.0, 1.0]
    for cores in (2, 4, 32):
        assert extrapolate(0.0, tasks, cores) >= 20.0
    assert extrapolate(2.0, [], 4) == 2.0
