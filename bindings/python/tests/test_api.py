"""The API surface: devices, optics, pupils, errors, and the checks on arrays (dtype, shape, layout)."""
import threading
import time

import numpy as np
import pytest

import holocl
from conftest import small_optics


def test_devices_and_default(device):
    devs = holocl.devices()
    assert devs, "no OpenCL device"
    for d in devs:
        assert d.name and d.platform
        assert d.supports("float")
    assert isinstance(device, holocl.Device)
    assert holocl.default_device() is device
    assert "/" in repr(device)


def test_device_filter_without_match_names_the_devices():
    with pytest.raises(holocl.Error) as e:
        holocl.Device.select("no-such-device-xyz")
    assert "no-such-device-xyz" in str(e.value)
    assert e.value.where.endswith("no-such-device-xyz")


def test_error_hierarchy():
    assert issubclass(holocl.Error, RuntimeError)
    assert issubclass(holocl.ArgumentError, holocl.Error)
    assert issubclass(holocl.ArgumentError, ValueError)


def test_optics_defaults_match_cpp():
    o = holocl.Optics()
    assert (o.rows, o.cols, o.pitch_um, o.f1_mm, o.padding) == (1080, 1920, 8.0, 400.0, 1)
    assert o.wavelengths_nm == [660.0, 520.0, 440.0]
    assert o.phase_range_pi == [2.0, 4.9, 6.1]
    assert o.channel_names == ["R", "G", "B"]
    assert o.eyebox_min_mm == pytest.approx(440e-6 * 400 / 8e-3)
    assert holocl.Optics.from_json(o.to_json()) == o


def test_optics_kwargs_and_validation():
    o = holocl.Optics(rows=16, cols=20, wavelengths_nm=[520])
    assert o.phase_range_pi == [2.0]  # as from_json: 2π for wavelengths other than the prototype's three
    assert o.channel_names == ["Y"]
    with pytest.raises(holocl.ArgumentError) as e:
        holocl.Optics(padding=3)
    assert "optics.padding" in str(e.value)
    assert isinstance(e.value, ValueError)
    with pytest.raises(ValueError, match="phase_range_pi"):
        holocl.Optics(wavelengths_nm=[520, 440], phase_range_pi=[2.0])
    with pytest.raises(holocl.ArgumentError, match="unknown key"):
        holocl.Optics.from_json('{"slm": {"rows": 4, "colz": 3}}')


def test_pupil_parse_round_trip_and_validate():
    p = holocl.Pupil(x=0.5, y=-0.25, z=3, d=1.5)
    assert (p.x, p.y, p.z, p.d, p.kind) == (0.5, -0.25, 3.0, 1.5, "disk")
    assert holocl.Pupil.parse(str(p)) == p
    q = holocl.parse_pupil("d=2,kind=hann,soft=0.1")
    assert q.kind == "hann" and q.soft_mm == 0.1 and q.d == 2
    with pytest.raises(ValueError, match="d must be > 0"):
        holocl.Pupil(d=0)
    with pytest.raises(holocl.ArgumentError, match="repeated|more than once"):
        holocl.parse_pupil("d=1,d=2")
    o = small_optics()
    with pytest.raises(holocl.ArgumentError, match="outside every colour's eyebox"):
        holocl.Pupil(x=1000, d=1).validate(o)


def test_view_rejects_bad_arrays_naming_the_argument(rng):
    o = small_optics()
    good = rng.normal(size=(3, 24, 32)).astype(np.float32)
    p = holocl.Pupil(d=2)
    with pytest.raises(TypeError, match=r"phase: expected dtype float32 or float64, got int32"):
        holocl.view(good.astype(np.int32), p, optics=o)
    with pytest.raises(TypeError, match="phase: expected dtype float32 or float64, got float16"):
        holocl.view(good.astype(np.float16), p, optics=o)
    with pytest.raises(ValueError, match=r"phase: expected shape \(3, 24, 32\)"):
        holocl.view(good[:, :, :31].copy(), p, optics=o)
    with pytest.raises(ValueError, match=r"phase: expected shape"):
        holocl.view(good[0], p, optics=o)
    with pytest.raises(ValueError, match="phase: the array is not C-contiguous"):
        holocl.view(np.asfortranarray(good), p, optics=o)
    strided = np.zeros((3, 24, 64), np.float32)[:, :, ::2]
    with pytest.raises(ValueError, match="phase: the array is not C-contiguous"):
        holocl.view(strided, p, optics=o)
    with pytest.raises(TypeError, match="phase: expected a float32 or float64 array"):
        holocl.view(good.tolist(), p, optics=o)
    with pytest.raises(TypeError, match="pupil: expected a holocl.Pupil"):
        holocl.view(good, 3.0, optics=o)
    with pytest.raises(holocl.ArgumentError, match=r"pupils\[1\]"):
        holocl.view(good, [p, holocl.Pupil(x=1e4, d=1)], optics=o)


def test_loss_and_gradient_rejects_bad_arguments(rng):
    o = small_optics()
    phase = rng.normal(size=(3, 24, 32))
    t = rng.random((2, 3, 24, 32))
    ps = [holocl.Pupil(d=2), holocl.Pupil(d=1, z=2)]
    with pytest.raises(TypeError, match="targets: expected dtype float64"):
        holocl.loss_and_gradient(phase, [1, 1, 1], ps, t.astype(np.float32), optics=o)
    with pytest.raises(ValueError, match=r"targets: expected shape \(2, 3, 24, 32\)"):
        holocl.loss_and_gradient(phase, [1, 1, 1], ps, t[:1], optics=o)
    with pytest.raises(ValueError, match=r"targets: expected 2 target image"):
        holocl.loss_and_gradient(phase, [1, 1, 1], ps, [t[0]], optics=o)
    with pytest.raises(TypeError, match=r"targets\[1\]: expected dtype float64"):
        holocl.loss_and_gradient(phase, [1, 1, 1], ps, [t[0], t[1].astype(np.float32)], optics=o)
    with pytest.raises(ValueError, match="scale: expected 3 value"):
        holocl.loss_and_gradient(phase, [1, 1], ps, t, optics=o)
    with pytest.raises(ValueError, match="pupils: expected at least one pupil"):
        holocl.loss_and_gradient(phase, [1, 1, 1], [], t[:0], optics=o)


def test_float64_input_computes_in_double(rng, fp64):
    o = small_optics()
    phase = rng.normal(size=(3, 24, 32))
    p = holocl.Pupil(d=3, z=2)
    i64 = holocl.view(phase, p, optics=o)
    i32 = holocl.view(phase.astype(np.float32), p, optics=o)
    assert i64.dtype == np.float64 and i32.dtype == np.float32
    assert np.abs(i64 - i32).max() < 1e-4 * np.abs(i64).max()


def test_read_only_and_batched_inputs(rng):
    o = small_optics()
    phase = rng.normal(size=(3, 24, 32)).astype(np.float32)
    phase.setflags(write=False)
    ps = [holocl.Pupil(d=2), holocl.Pupil(x=1, d=2, z=-3)]
    batch = holocl.view(phase, ps, optics=o)
    assert batch.shape == (2, 3, 24, 32)
    for j, p in enumerate(ps):
        np.testing.assert_array_equal(batch[j], holocl.view(phase, p, optics=o))
    np.testing.assert_array_equal(batch[1], holocl.view(phase, str(ps[1]), optics=o))


def test_model_class_matches_functions(rng):
    o = small_optics(padding=2)
    phase = rng.normal(size=(3, 24, 32)).astype(np.float32)
    m = holocl.Model(o)
    with pytest.raises(ValueError, match="set_phase"):
        m.view(holocl.Pupil(d=2))
    m.set_phase(phase)
    p = holocl.Pupil(x=0.3, d=2.5, z=4)
    np.testing.assert_array_equal(m.view(p), holocl.view(phase, p, optics=o))
    with pytest.raises(TypeError, match="phase: expected dtype float32"):
        m.set_phase(phase.astype(np.float64))
    g = m.pupil_gain(holocl.Pupil(d=2))
    assert g.shape == (3, 48, 64) and g.dtype == np.complex64
    assert m.fft_count > 0


def test_torch_tensors_in_and_out(rng):
    torch = pytest.importorskip("torch")
    o = small_optics()
    phase = rng.normal(size=(3, 24, 32)).astype(np.float32)
    p = holocl.Pupil(d=2, z=1)
    t = torch.from_numpy(phase.copy())
    out = holocl.view(t, p, optics=o)
    assert isinstance(out, torch.Tensor) and out.dtype == torch.float32
    np.testing.assert_array_equal(out.numpy(), holocl.view(phase, p, optics=o))
    with pytest.raises(ValueError, match="requires grad"):
        holocl.view(t.clone().requires_grad_(True), p, optics=o)
    with pytest.raises(ValueError, match="not C-contiguous"):
        holocl.view(torch.from_numpy(np.ascontiguousarray(phase.transpose(0, 2, 1))).transpose(1, 2), p, optics=o)
    r = holocl.loss_and_gradient(t.double(), [1, 1, 1], [p], torch.ones(1, 3, 24, 32, dtype=torch.float64), optics=o)
    assert isinstance(r.grad_phase, torch.Tensor) and r.grad_phase.dtype == torch.float64


def test_gil_is_released_during_device_work(rng):
    """A second Python thread keeps running while the first is inside a long optimize()."""
    o = small_optics(rows=96, cols=128)
    lf = holocl.scene("plane", 3, optics=o, seed=1)
    errors = []
    ticks = 0

    def work():
        try:
            holocl.optimize(lf, o, iterations=25, pupils=2, probe_every=0)
        except BaseException as e:  # reported below: a dead worker must not leave the loop spinning
            errors.append(e)

    t = threading.Thread(target=work)
    t0 = time.perf_counter()
    t.start()
    while t.is_alive():
        ticks += 1
        time.sleep(0.001)
    t.join()
    elapsed = time.perf_counter() - t0
    assert not errors, errors
    # With the GIL held through the C++ call this loop could not run until optimize returned; released, it ticks
    # about once a millisecond. Ask for 2 % of that, so a loaded machine does not fail the test.
    assert ticks > 0.02 * elapsed / 0.001, (ticks, elapsed)


def test_every_fft_backend_gives_the_same_view(rng, device):
    o = small_optics(rows=24, cols=40)
    phase = rng.normal(size=(3, 24, 40)).astype(np.float32)
    p = holocl.Pupil(x=0.2, d=2.5, z=3)
    ref = holocl.view(phase, p, optics=o)
    backends = device.fft_backends
    assert backends
    for b in backends:
        got = holocl.view(phase, p, optics=o, fft=b)
        assert np.abs(got - ref).max() < 1e-5 * np.abs(ref).max(), b
    with pytest.raises(holocl.ArgumentError, match="fft"):
        holocl.view(phase, p, optics=o, fft="cufft")
