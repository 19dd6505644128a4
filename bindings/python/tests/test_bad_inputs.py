"""The bad-input catalogue (docs/bad-inputs.md), Python half: each row("Y..") call passes one bad argument and checks
the exception type and its exact message. test_bad_inputs.cpp (catalogue_rows_all_have_tests) checks that every id
here is a row of the catalogue and the other way round.
"""
import numpy as np
import pytest

import holocl


def row(row_id, call, exc_type, message):
    with pytest.raises(exc_type) as info:
        call()
    assert str(info.value) == message, f"catalogue row {row_id}"


def optics():
    return holocl.Optics(rows=24, cols=32)


def test_arrays():
    o = optics()
    good = np.zeros((3, 24, 32), np.float32)
    p = holocl.Pupil(d=2)
    row("Y1", lambda: holocl.view(good.astype(np.int32), p, optics=o), TypeError,
        "phase: expected dtype float32 or float64, got int32")
    row("Y2", lambda: holocl.view(good[:, :, :31].copy(), p, optics=o), ValueError,
        "phase: expected shape (3, 24, 32) (channels, rows, cols) for the optics' 3 channel(s) and 24×32 SLM, "
        "got (3, 24, 31)")
    row("Y3", lambda: holocl.view(np.asfortranarray(good), p, optics=o), ValueError,
        "phase: the array is not C-contiguous (use numpy.ascontiguousarray or .contiguous())")
    row("Y4", lambda: holocl.view(good.tolist(), p, optics=o), TypeError,
        "phase: expected a float32 or float64 array (numpy, or a DLPack tensor such as torch), got list")
    # Regression: a NaN phase used to be uploaded and returned an image of NaNs.
    bad = good.copy()
    bad[1, 2, 3] = np.nan
    row("Y5", lambda: holocl.view(bad, p, optics=o), ValueError,
        "phase: holds a non-finite value (NaN or Inf) at index (1, 2, 3)")
    t = np.zeros((1, 3, 24, 32))
    t[0, 0, 0, 0] = np.inf
    row("Y6", lambda: holocl.loss_and_gradient(good.astype(np.float64), [1, 1, 1], [p], t, optics=o), ValueError,
        "targets: holds a non-finite value (NaN or Inf) at index (0, 0, 0, 0)")
    row("Y7", lambda: holocl.loss_and_gradient(good.astype(np.float64), [1, 1, 1], [p],
                                               np.zeros((1, 3, 24, 32), np.float32), optics=o), TypeError,
        "targets: expected dtype float64 (the precision of this call), got float32")
    row("Y8", lambda: holocl.loss_and_gradient(good.astype(np.float64), [1, 1], [p], np.zeros((1, 3, 24, 32)),
                                               optics=o), ValueError,
        "scale: expected 3 value(s), one per channel, got 2")
    row("Y9", lambda: holocl.loss_and_gradient(good.astype(np.float64), [1, 1, 1], [], np.zeros((0, 3, 24, 32)),
                                               optics=o), ValueError,
        "pupils: expected at least one pupil")


def test_pupils_and_optics():
    o = optics()
    good = np.zeros((3, 24, 32), np.float32)
    row("Y10", lambda: holocl.view(good, 3.0, optics=o), TypeError,
        "pupil: expected a holocl.Pupil, a 'x=MM,y=MM,z=MM,d=MM' string or a sequence of them, got float")
    row("Y11", lambda: holocl.Pupil(d=0), ValueError, "Pupil: the diameter d must be > 0 mm, got 0.000000")
    row("Y12", lambda: holocl.Pupil(d=float("nan")), ValueError,
        "Pupil: x, y, z, d, soft_mm and filter_radius_mm must be finite (mm)")
    row("Y13", lambda: holocl.parse_pupil("d=1,d=2"), holocl.ArgumentError, "pupil: key 'd' given more than once")
    row("Y14", lambda: holocl.Pupil(x=1000, d=1).validate(o), holocl.ArgumentError,
        "pupil: pupil x=1000,y=0,z=0,d=1 lies entirely outside every colour's eyebox (the largest spans ±16.5 mm); "
        "no light would pass")
    row("Y15", lambda: holocl.Optics(rows=0), holocl.ArgumentError,
        "optics.slm.rows: expected an integer in [1, 32768], got 0")
    row("Y16", lambda: holocl.Optics(pitch_um=float("inf")), holocl.ArgumentError,
        "optics.slm.pitch_um: expected a positive finite number (µm), got inf")
    row("Y17", lambda: holocl.Optics(wavelengths_nm=[520, 640], phase_range_pi=[2]), holocl.ArgumentError,
        "optics.phase_range_pi: expected one entry per wavelength (2), got 1")
    row("Y18", lambda: holocl.Optics.from_json('{"padding": 4294967297}'), holocl.ArgumentError,
        "optics: padding: expected the integer 1 or 2, got 4294967297")
    row("Y19", lambda: holocl.view(good, holocl.Pupil(d=2), optics="not optics"), TypeError,
        "optics: expected a holocl.Optics or None, got str")
    row("Y20", lambda: holocl.read_exr("/nonexistent/x.exr"), holocl.Error, "/nonexistent/x.exr: no such file")
