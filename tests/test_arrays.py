"""`jaxplan._arrays.device_f32`: host arrays reach the device without a compiled conversion (a new process's
start-up), with the values NumPy's float32 rounding gives; JAX arrays and tracers are converted on the device."""

import jax
import jax.monitoring as mon
import jax.numpy as jnp
import numpy as np

from jaxplan._arrays import device_f32

_EVENTS: list[str] = []
_ARMED = [False]


def _listen(event, duration, **kw):
    if _ARMED[0] and ("compile" in event or "lower" in event.lower()):
        _EVENTS.append(event)


mon.register_event_duration_secs_listener(_listen)


def test_host_arrays_of_new_shapes_compile_nothing():
    rng = np.random.default_rng(0)
    arrays = [rng.random((7 + k, 3 + k % 2)) for k in range(5)]  # float64, shapes nothing else uses
    _EVENTS.clear()
    _ARMED[0] = True
    try:
        out = [device_f32(a) for a in arrays] + [device_f32([[1.0, 2.0], [3.0, 4.5]])]
    finally:
        _ARMED[0] = False
    assert _EVENTS == []
    for a, x in zip(arrays, out):
        assert isinstance(x, jax.Array) and x.dtype == jnp.float32
        np.testing.assert_array_equal(np.asarray(x), a.astype(np.float32))
    np.testing.assert_array_equal(np.asarray(out[-1]), [[1.0, 2.0], [3.0, 4.5]])


def test_jax_arrays_and_tracers_stay_on_the_device():
    x = jnp.arange(4, dtype=jnp.float32)
    assert device_f32(x) is x
    y = device_f32(jnp.arange(4))  # int32 → float32 on the device
    assert y.dtype == jnp.float32 and np.asarray(y).tolist() == [0.0, 1.0, 2.0, 3.0]
    assert jax.jit(lambda v: device_f32(v) * 2)(jnp.arange(3)).tolist() == [0.0, 2.0, 4.0]
