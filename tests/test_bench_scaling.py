"""The scaling benchmark's N-worker model (`jaxplan.bench.scaling`): it replays one worker's run exactly, charges
each worker its start-up once, slows tasks that share a machine by the measured contention, and never beats the
longest task."""

import pytest

from jaxplan.bench.scaling import (contention, core_efficiency, extrapolate, grid_digest, median_tasks, mirrored_order,
                                   pool_startup_s, startup_s)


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


def test_contention_is_the_matched_tiles_time_ratio():
    alone = [{"tile": 0, "task_s": 2.0}, {"tile": 1, "task_s": 6.0}, {"tile": 5, "task_s": 100.0}]
    beside = [{"tile": 1, "task_s": 9.0}, {"tile": 0, "task_s": 3.0}, {"tile": 7, "task_s": 1.0}]  # other order
    assert contention(alone, beside) == pytest.approx(12.0 / 8.0)  # tiles 5 and 7 have no partner
    assert contention(alone, []) == 1.0


def test_contention_slows_shared_machines_not_one_worker():
    tasks = [1.0, 1.0, 1.0, 1.0]  # no start-up
    assert extrapolate(0.5, tasks, 1, 1.5) == pytest.approx(4.5)  # one worker: alone on its machine
    assert extrapolate(0.0, tasks, 2, 1.5) == pytest.approx(3.0)  # two tasks per worker, each 1.5 s
    assert extrapolate(0.0, tasks, 2, 1.5) > extrapolate(0.0, tasks, 2)
    # The start-up is not slowed: 4 s of it, then one 1-s task per worker at 2x.
    assert extrapolate(0.0, [5.0, 1.0, 1.0, 1.0], 4, 2.0) == pytest.approx(6.0)


def test_core_efficiency_counts_the_cpu_seconds_the_one_worker_run_used():
    """1-worker tasks of 100 s that kept 1.1 cores busy did 110 CPU seconds of work; a 2-worker wall of 55 s offers
    110 core seconds: all used (1.0), where the wall times alone give 100 / 110."""
    fig = {"task_s_sum_ray_1": 100.0, "task_cores_ray_1": 1.1, "wall_s_ray_2": 55.0}
    assert core_efficiency(fig) == pytest.approx(1.0)
    fig["task_cores_ray_1"] = 1.0
    assert core_efficiency(fig) == pytest.approx(100.0 / 110.0)


def test_rounds_mirror_each_other_so_a_drift_favours_no_run():
    runs = ("a", "b", "c", "d")
    order = mirrored_order(runs, 2, seed=3)
    assert sorted(order[:4]) == sorted(runs) and order[4:] == order[:4][::-1]
    mean_pos = {k: sum(i for i, x in enumerate(order) if x == k) / 2 for k in runs}
    assert len(set(mean_pos.values())) == 1  # a speed that drifts linearly over the span moves every run alike
    assert mirrored_order(runs, 3, seed=3)[8:] == order[:4]
    assert mirrored_order(runs, 2, seed=3) == order  # seeded


def test_median_tasks_are_per_tile_over_rounds():
    r1 = [{"tile": 2, "task_s": 5.0, "cpu_s": 5.0}, {"tile": 0, "task_s": 1.0, "cpu_s": 1.0}]
    r2 = [{"tile": 0, "task_s": 3.0, "cpu_s": 2.0}, {"tile": 2, "task_s": 7.0, "cpu_s": 6.0}]
    r3 = [{"tile": 2, "task_s": 6.0, "cpu_s": 6.5}, {"tile": 0, "task_s": 2.0, "cpu_s": 1.5}]
    med = median_tasks([r1, r2, r3])
    assert [t["tile"] for t in med] == [2, 0]  # the first round's order (a 1-worker run's submission order)
    assert [(t["task_s"], t["cpu_s"]) for t in med] == [(6.0, 6.0), (2.0, 1.5)]


def test_grid_digest_tells_grids_apart():
    import numpy as np
    from types import SimpleNamespace

    a = SimpleNamespace(status=np.array([1, 0, 1], np.int8), q=np.zeros((3, 6), np.float32))
    b = SimpleNamespace(status=a.status.copy(), q=a.q.copy())
    assert grid_digest(a, ("status", "q")) == grid_digest(b, ("status", "q"))
    b.q[1, 2] = 1e-7
    assert grid_digest(a, ("status", "q")) != grid_digest(b, ("status", "q"))
    c = SimpleNamespace(status=a.status.astype(np.int16), q=a.q)  # same values, another array
    assert grid_digest(a, ("status", "q")) != grid_digest(c, ("status", "q"))


def test_start_up_from_the_second_workers_first_tile():
    """Tiles go heaviest first, so the 1-worker run's first task minus the median is mostly that tile's weight; the
    pool run's second worker starts on another tile, whose 1-worker time has no start-up in it."""
    alone = [{"tile": 9, "task_s": 20.0}, {"tile": 4, "task_s": 6.0}, {"tile": 1, "task_s": 2.0}, {"tile": 2, "task_s": 2.0}]
    beside = [{"tile": 4, "task_s": 11.0, "pid": 8}, {"tile": 9, "task_s": 24.0, "pid": 7},
              {"tile": 1, "task_s": 2.0, "pid": 8}, {"tile": 2, "task_s": 2.0, "pid": 7}]  # finishing order
    assert startup_s([t["task_s"] for t in alone]) == pytest.approx(18.0)  # the old estimate: mostly tile 9
    assert pool_startup_s(alone, beside) == pytest.approx(5.0)  # worker 8: tile 4 took 11 s against 6 s alone
    assert pool_startup_s(alone, beside, slowdown=1.5) == pytest.approx(2.0)
    assert pool_startup_s(alone, beside[1:2]) is None  # only the 1-worker run's first tile started a worker
    # The model charges each worker that start-up once (the 1-worker run's first task is taken to include it).
    assert extrapolate(0.0, [25.0, 6.0, 2.0, 2.0], 2, startup=5.0) == pytest.approx(25.0)
    assert extrapolate(0.0, [25.0, 6.0, 2.0, 2.0], 2) > extrapolate(0.0, [25.0, 6.0, 2.0, 2.0], 2, startup=5.0)


def _record():
    """A `measure` record of two rounds: ray_1 runs its tiles one by one, the pools two at a time."""
    def tasks(times, cores=1.0, pids=(1, 2)):
        return [{"tile": i, "task_s": t, "cpu_s": cores * t, "pid": pids[k % len(pids)]} for k, (i, t) in enumerate(times)]

    slow = {"cpu": {"slowdown": 1.2}, "memory": {"slowdown": 1.0}}
    return {
        "walls_s_local": [30.0, 34.0], "walls_s_tiles_local": [12.0, 14.0], "walls_s_ray_1": [21.0, 23.0],
        "walls_s_ray_2": [12.0, 13.0],
        "tasks_tiles_local": [tasks([(0, 6.0), (1, 6.0), (2, 6.0), (3, 6.0)])] * 2,
        "tasks_ray_1": [tasks([(0, 5.0), (1, 5.0), (2, 5.0), (3, 5.0)], 1.1, (9,)),
                        tasks([(0, 5.0), (1, 5.0), (2, 5.0), (3, 7.0)], 1.1, (9,))],
        "tasks_ray_2": [tasks([(0, 6.0), (1, 6.0), (2, 6.0), (3, 6.0)])] * 2,
        "phases_s_local": {"ompl_jobs": 10}, "phases_s_tiles_local": {"ompl_jobs": 12},
        "pair_slowdown_before": slow, "pair_slowdown_after": slow,
        "efficiency_2": 99.0,  # a stale figure: recomputed
    }


def test_figures_come_from_the_medians_of_the_rounds():
    from jaxplan.bench.scaling import figures

    rec = _record()
    fig = figures(rec)
    assert rec["efficiency_2"] == 99.0 and "model_error" not in rec  # the record is not changed
    assert fig["wall_s_ray_1"] == 22.0 and fig["wall_s_ray_2"] == 12.5
    assert fig["efficiency_2"] == pytest.approx(22.0 / 25.0)
    assert fig["task_s_sum_ray_1"] == pytest.approx(21.0)  # per tile, the median over the rounds (tile 3: 6 s)
    assert fig["task_cores_ray_1"] == pytest.approx(1.1)
    assert fig["contention_excluded_tiles"] == [0, 1]  # each worker's first tile (ray_1: 0; the pool: 0 and 1)
    assert fig["contention"] == pytest.approx(12.0 / 11.0)  # tiles 2 and 3
    assert fig["contention_with_first_tiles"] == pytest.approx(24.0 / 21.0)
    assert fig["serial_s"] == pytest.approx(1.0)
    assert fig["cpu_pair_slowdown"] == pytest.approx(1.2)
    assert fig["startup_s"] == pytest.approx(6.0 - fig["contention"] * 5.0)  # the second pool worker's first tile
    check = fig["extrapolation"]["check_2_cores_s"]
    assert fig["model_error"] == pytest.approx(abs(check - 12.5) / 12.5)


@pytest.mark.parametrize("name", ["scaling.json", "scaling_dense.json"])
def test_the_stored_figures_are_what_the_code_derives_from_the_stored_measurements(name):
    """The README's scaling tables come from these JSONs: every derived figure in them must be the one `figures`
    computes from their own measurements (a changed formula needs the benchmark re-run, or a mend here)."""
    import json
    from pathlib import Path

    from jaxplan.bench.scaling import figures

    stored = json.loads((Path(__file__).parents[1] / "benchmarks" / name).read_text())
    again = json.loads(json.dumps(figures(stored)))
    assert again == stored


def test_contention_leaves_out_the_tiles_that_carry_a_start_up():
    from jaxplan.bench.scaling import first_tiles

    alone = [{"tile": 0, "task_s": 9.0, "pid": 7}, {"tile": 1, "task_s": 2.0, "pid": 7}, {"tile": 2, "task_s": 3.0, "pid": 7}]
    beside = [{"tile": 2, "task_s": 8.0, "pid": 2}, {"tile": 0, "task_s": 7.0, "pid": 1}, {"tile": 1, "task_s": 2.5, "pid": 1}]
    assert first_tiles([alone]) == {0} and first_tiles([alone[::-1]]) == {2}
    firsts = first_tiles([alone]) | first_tiles([beside])  # tile 0 (7's, 1's first) and tile 2 (2's first)
    assert firsts == {0, 2}
    assert contention(alone, beside, firsts) == pytest.approx(2.5 / 2.0)
    assert contention(alone, beside) == pytest.approx(17.5 / 14.0)


def _cli(capsys, *argv):
    from jaxplan.cli import main

    try:
        code = main(list(argv))
    except SystemExit as e:
        code = e.code
    return code, capsys.readouterr()


def test_figures_from_a_stored_json_keep_its_run_and_name_this_code(tmp_path, capsys):
    import json

    from jaxplan.bench.scaling import figures

    stored = {"benchmark": "scaling", "commit": "abc1234", "machine": {"cores": 2}, **_record()}
    src = tmp_path / "scaling.json"
    src.write_text(json.dumps(stored))
    out = tmp_path / "again.json"
    code, _ = _cli(capsys, "bench", "scaling", "--figures-from", str(src), "--json", str(out))
    assert code in (0, None)
    got = json.loads(out.read_text())
    assert got["commit"] == "abc1234" and got["machine"] == {"cores": 2} and got["figures_commit"]
    assert got["efficiency_2"] == pytest.approx(22.0 / 25.0)  # recomputed, not the stale 99
    assert {k: v for k, v in got.items() if k != "figures_commit"} == json.loads(json.dumps(figures(stored)))


def _spoilt(**change) -> str:
    import json

    rec = {"benchmark": "scaling", **_record()}
    for k, v in change.items():
        rec[k] = v
    return json.dumps(rec)


@pytest.mark.parametrize("content, message", [
    ("not json", "cannot read"),
    ('{"benchmark": "online"}', "is not a scaling benchmark's JSON (benchmark = 'online')"),
    ('{"benchmark": "scaling", "walls_s_local": [1.0]}', "lacks the measurement 'walls_s_tiles_local'"),
    (_spoilt(walls_s_ray_2=["12 s"]), "walls_s_ray_2 must be a non-empty list of positive seconds, got ['12 s']"),
    (_spoilt(tasks_ray_1=[[{"tile": 0, "task_s": 5.0, "cpu_s": 5.0}]]), "tasks_ray_1[0] holds {'tile': 0"),
    (_spoilt(tasks_tiles_local=[]), "tasks_tiles_local must be a non-empty list of rounds"),
    (_spoilt(phases_s_local={"ompl_jobs": None}), "phases_s_local.ompl_jobs must be a number, got None"),
    (_spoilt(pair_slowdown_after={"cpu": {}}), "pair_slowdown_after.cpu.slowdown must be a number, got {}"),
])
def test_figures_from_a_bad_file_is_one_clear_error(tmp_path, capsys, content, message):
    src = tmp_path / "bad.json"
    src.write_text(content)
    code, cap = _cli(capsys, "bench", "scaling", "--figures-from", str(src))
    assert code not in (0, None)
    assert message in cap.err and str(src) in cap.err and "Traceback" not in cap.err


def test_figures_from_a_benchmark_without_measurements_is_refused(tmp_path, capsys):
    src = tmp_path / "online.json"
    src.write_text('{"benchmark": "online"}')
    code, cap = _cli(capsys, "bench", "online", "--figures-from", str(src))
    assert code not in (0, None) and "the online benchmark keeps no measurements" in cap.err
