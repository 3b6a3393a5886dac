"""The fill-in worker: workers that share a persistent compilation cache warm up one after another."""

import threading
import time

import jax

from jaxplan.grid import worker


def test_workers_sharing_a_cache_warm_up_one_at_a_time(tmp_path):
    old = jax.config.jax_compilation_cache_dir
    jax.config.update("jax_compilation_cache_dir", str(tmp_path))
    spans = {}

    def warm(name, delay):
        time.sleep(delay)
        with worker._one_at_a_time():
            t = time.perf_counter()
            time.sleep(0.3)
            spans[name] = (t, time.perf_counter())

    try:
        threads = [threading.Thread(target=warm, args=("first", 0.0)), threading.Thread(target=warm, args=("second", 0.05))]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
    finally:
        jax.config.update("jax_compilation_cache_dir", old)
    assert spans["second"][0] >= spans["first"][1]  # the second waited for the first to finish
    assert (tmp_path / "jaxplan-warm-up.lock").exists()


