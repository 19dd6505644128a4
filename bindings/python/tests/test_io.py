"""Round trips: EXR images, light fields (numpy ↔ C++ ↔ file), zero-copy views."""
import numpy as np
import pytest

import holocl
from conftest import small_optics, write_optics


def test_exr_round_trip_is_bit_exact(workdir, rng):
    data = rng.random((3, 17, 23)).astype(np.float32) * 5 - 1
    path = workdir / "img.exr"
    holocl.write_exr(str(path), data, attributes={"note": "hello", "gain": 2.5, "v": [1.0, 2.0]})
    img = holocl.read_exr(str(path))
    assert (img.rows, img.cols, img.channels) == (17, 23, ["R", "G", "B"])
    np.testing.assert_array_equal(img.data, data)
    a = img.attributes
    assert a["note"] == "hello" and a["gain"] == 2.5 and a["v"] == [1.0, 2.0]
    # float64 is stored as float32 (an EXR holds float32)
    holocl.write_exr(str(path), data.astype(np.float64)[:1], channels=["Y"])
    img = holocl.read_exr(str(path))
    assert img.channels == ["Y"]
    np.testing.assert_array_equal(img.data, data[:1])
    # an Image object round-trips with its attributes
    holocl.write_exr(str(workdir / "again.exr"), img)
    np.testing.assert_array_equal(holocl.read_exr(str(workdir / "again.exr")).data, data[:1])


def test_exr_errors(workdir):
    with pytest.raises(holocl.Error, match="missing.exr"):
        holocl.read_exr(str(workdir / "missing.exr"))
    with pytest.raises(ValueError, match="channels: expected 2 name"):
        holocl.write_exr(str(workdir / "x.exr"), np.zeros((2, 4, 4), np.float32), channels=["A"])
    with pytest.raises(TypeError, match="data: expected dtype"):
        holocl.write_exr(str(workdir / "x.exr"), np.zeros((1, 4, 4), np.int16))
    with pytest.raises(holocl.Error, match="output directory"):
        holocl.write_exr(str(workdir / "no" / "such" / "x.exr"), np.zeros((1, 4, 4), np.float32))


def test_image_data_is_a_view():
    img = holocl.Image(np.zeros((1, 3, 4), np.float32))
    img.data[0, 1, 2] = 7
    assert img.data[0, 1, 2] == 7
    assert not img.data.flags.owndata


def _geometry():
    return holocl.LightFieldGeometry(view_rows=3, view_cols=4, baseline_mm=0.5, pitch_um=8.0, f1_mm=100.0)


def test_lightfield_from_numpy_and_file_round_trip(workdir, rng):
    data = rng.random((3, 4, 3, 10, 12)).astype(np.float32)
    lf = holocl.LightField(data, _geometry())
    assert (lf.view_rows, lf.view_cols, lf.rows, lf.cols, lf.channels) == (3, 4, 10, 12, ["R", "G", "B"])
    np.testing.assert_array_equal(lf.data, data)
    np.testing.assert_array_equal(lf.view(2, 1), data[2, 1])
    assert lf.geometry.view_x_mm(0) == pytest.approx(-0.75)
    path = workdir / "lf.exr"
    lf.write(str(path), attributes={"holocl.scene": "test"})
    back = holocl.LightField.read(str(path))
    np.testing.assert_array_equal(back.data, data)
    g = back.geometry
    assert (g.view_rows, g.view_cols) == (3, 4)
    assert g.baseline_mm == pytest.approx(0.5) and g.pitch_um == pytest.approx(8.0) and g.f1_mm == pytest.approx(100)
    assert back.attributes["holocl.scene"] == "test"
    info = holocl.read_lightfield_info(str(path))
    assert (info["rows"], info["cols"], info["channels"]) == (10, 12, ["R", "G", "B"])
    np.testing.assert_array_equal(holocl.read_lightfield(str(path)).data, data)


def test_lightfield_data_is_a_view(rng):
    lf = holocl.LightField(rng.random((2, 2, 1, 5, 6)), _geometry_2x2(), channels=["Y"])
    assert lf.data.dtype == np.float32 and not lf.data.flags.owndata
    lf.data[1, 0, 0, 2, 3] = 42
    assert lf.view(1, 0)[0, 2, 3] == 42


def _geometry_2x2():
    return holocl.LightFieldGeometry(2, 2, 0.5, 8.0, 100.0)


def test_lightfield_construction_errors(rng):
    with pytest.raises(ValueError, match=r"data: expected shape \(\*, \*, \*, \*, \*\)"):
        holocl.LightField(rng.random((3, 4, 10, 12)).astype(np.float32), _geometry())
    with pytest.raises(ValueError, match="geometry: has 3×4 views but data has 2×4"):
        holocl.LightField(rng.random((2, 4, 3, 5, 5)).astype(np.float32), _geometry())
    with pytest.raises(ValueError, match="give geometry="):
        holocl.LightField(rng.random((2, 2, 1, 5, 5)).astype(np.float32))
    bad = rng.random((2, 2, 1, 5, 5)).astype(np.float32)
    bad[1, 1, 0, 0, 0] = np.nan
    with pytest.raises(holocl.ArgumentError, match="r1_c1"):
        holocl.LightField(bad, _geometry_2x2())
    with pytest.raises(TypeError, match="data: expected dtype"):
        holocl.LightField(np.zeros((2, 2, 1, 5, 5), np.int32), _geometry_2x2())
    with pytest.raises(IndexError):
        holocl.LightField(np.zeros_like(bad), _geometry_2x2()).view(2, 0)


def test_lightfield_geometry_from_optics(rng):
    o = small_optics()
    lf = holocl.LightField(rng.random((3, 3, 3, o.rows, o.cols)), optics=o)
    g = holocl.LightFieldGeometry.for_optics(o, 3, 3)
    assert lf.geometry.baseline_mm == pytest.approx(g.baseline_mm)
    assert g.baseline_mm == pytest.approx(o.eyebox_min_mm / 2)
    assert lf.default_optics().rows == o.rows


def test_scene_matches_cli_scene(workdir, cli):
    o = small_optics(rows=40, cols=56)
    opath = write_optics(workdir / "optics.json", o)
    cli("scene", "--builtin", "layers", "--views", "3x4", "--size", "40x56", "--optics", opath, "--seed", 7,
        "--out", workdir / "lf.exr")
    ref = holocl.LightField.read(str(workdir / "lf.exr"))
    lf = holocl.scene("layers", (3, 4), optics=o, seed=7)
    np.testing.assert_array_equal(lf.data, ref.data)
    assert lf.geometry.baseline_mm == pytest.approx(ref.geometry.baseline_mm, rel=1e-6)
    assert holocl.Optics.from_json(ref.attributes["holocl.optics"]) == o
    assert lf.attributes["holocl.scene"] == ref.attributes["holocl.scene"]
    assert set(holocl.builtin_scenes()) >= {"layers", "cards", "targets", "plane"}
    with pytest.raises(holocl.Error, match="nonesuch"):
        holocl.scene("nonesuch", 3, optics=o)


def test_phase_written_by_cli_reads_back(workdir, cli):
    o = small_optics(rows=16, cols=20, wavelengths=(520.0,))
    cli("phase", "--optics", write_optics(workdir / "o.json", o), "--seed", 3, "--out", workdir / "phase.exr")
    img = holocl.read_exr(str(workdir / "phase.exr"))
    assert img.channels == ["Y"] and img.data.shape == (1, 16, 20)
    assert holocl.Optics.from_json(img.attributes["holocl.optics"]) == o
    assert 2.0 < img.data.std() < 4.5  # N(0, π)


def test_lightfield_name_and_depth_range_round_trip(workdir, rng):
    lf = holocl.LightField(rng.random((2, 2, 1, 5, 6)).astype(np.float32), _geometry_2x2(), channels=["Y"])
    assert lf.name == "lightfield" and lf.depth_range_mm is None
    lf.depth_range_mm = (1.5, 9.0)
    lf.write(str(workdir / "deep.exr"))
    back = holocl.LightField.read(str(workdir / "deep.exr"))
    assert back.name == "deep" and back.depth_range_mm == pytest.approx((1.5, 9.0))
    assert holocl.resample_pixels(back, 10, 12).depth_range_mm == pytest.approx((1.5, 9.0))
    assert holocl.scene("plane", 2, optics=small_optics()).name == "plane"
