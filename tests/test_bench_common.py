"""The benchmarks' machine probes (jaxplan.bench.common)."""

import pytest

from jaxplan.bench.common import PAIR_WORKLOADS, pair_slowdown


def test_pair_slowdown_times_each_workload_alone_and_two_at_once():
    out = pair_slowdown(rounds=2, workloads={"cpu": "sum(range(200_000))", "sleep": "import time; time.sleep(0.2)"})
    assert set(out) == {"cpu", "sleep"}
    for r in out.values():
        assert r["alone_s"] > 0 and r["pair_s"] > 0
        assert r["slowdown"] == pytest.approx(r["pair_s"] / r["alone_s"])
    # a sleeping process takes no core: two at once take as long as one (the timer is the workload's own)
    assert out["sleep"]["alone_s"] == pytest.approx(0.2, abs=0.05)
    assert out["sleep"]["slowdown"] == pytest.approx(1.0, abs=0.25)


def test_pair_slowdown_reports_a_failing_workload():
    with pytest.raises(RuntimeError, match="exited with 1"):
        pair_slowdown(rounds=1, workloads={"bad": "raise SystemExit(1)"})


def test_the_shipped_workloads_are_the_cpu_and_memory_probes():
    assert set(PAIR_WORKLOADS) == {"cpu", "memory"}
    for code in PAIR_WORKLOADS.values():
        compile(code, "<workload>", "exec")
