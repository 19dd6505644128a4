"""Display calibration from Python (docs/calibration.md): the manifest form and the live-camera form of
holocl.calibrate, the CLI's files read by Python, and the example."""
import json
import pathlib
import subprocess
import sys

import numpy as np
import pytest

import holocl

BASE = {"slm": {"rows": 24, "cols": 32}, "wavelengths_nm": [520], "f1_mm": 100.0}
HIDDEN = {"zernike_waves": [{"2": 0.2, "4": 0.3, "6": -0.1}], "zero_order": [[0.1, 0.05]],
          "illumination": [{"x_mm": 0.01, "y_mm": 0.0, "waist_mm": 0.2}], "pupil_offset_mm": [[0.1, -0.05]]}
EXAMPLE = pathlib.Path(__file__).resolve().parents[1] / "examples" / "calibrate_display.py"


def optics(display=None):
    return holocl.Optics.from_json(json.dumps({**BASE, **({"display": display} if display else {})}))


def test_manifest_form_recovers_the_hidden_display(workdir):
    # Simulated captures at 1e5 photons (0.3 % noise): the fit gains more than 10 dB of held-out prediction PSNR
    # over the ideal model and recovers the tilt to 0.02 waves (the benchmark's bound, bench/calibrate.py).
    nominal, hidden = optics(), optics(HIDDEN)
    m = holocl.probes(nominal, str(workdir / "cal"), count=4)
    assert len(m.captures) == 4 * 9 * 2
    holocl.capture(m, hidden, photons=1e5, bits=16)
    r = holocl.calibrate(str(workdir / "cal" / "captures.json"), nominal, max_noll=6, iterations=200)
    assert r.heldout_psnr_fitted[0] > r.heldout_psnr_nominal[0] + 10
    z = json.loads(r.fitted.to_json())["display"]["zernike_waves"][0]
    assert abs(z["2"] - 0.2) < 0.02
    doc = json.loads(r.json())
    assert len(doc["captures"]) == len(m.captures) and doc["settings"]["max_noll"] == 6
    r.write_png(str(workdir / "calibration.png"))
    assert (workdir / "calibration.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.skipif(not holocl.registration_available(), reason="holocl built without OpenCV")
def test_registered_camera_of_another_size(workdir):
    # A camera 1.05x the SLM's scale, shifted by (2.5, -1.5) px, 60x80 pixels: the dots are all found, the
    # homography's scale is the warp's (0.01: the fit's RMS is a few hundredths of a pixel) and the registered
    # captures fit 10 dB above the ideal model. HIDDEN tilts the dot pupil, so the translation is not compared.
    nominal, hidden = optics(), optics(HIDDEN)
    m = holocl.probes(nominal, str(workdir / "cal"), count=4, pattern="dots")
    holocl.capture(m, hidden, photons=1e5, bits=16, warp=[1.05, 0, 2.5, 0, 1.05, -1.5], camera_size=(30, 40))
    with pytest.raises(ValueError, match="--register"):
        holocl.calibrate(m, nominal, max_noll=6, iterations=5)
    r = holocl.calibrate(m, nominal, max_noll=6, iterations=200, register=True)
    reg = r.registration
    assert reg["matched"] == reg["dots"] and reg["camera_rows"] == 30 and reg["camera_cols"] == 40
    assert abs(reg["homography"][0] - 1.05) < 0.01 and abs(reg["homography"][4] - 1.05) < 0.01
    assert r.heldout_psnr_fitted[0] > r.heldout_psnr_nominal[0] + 10
    assert json.loads(r.json())["registration"]["matched"] == reg["matched"]


def test_live_camera_form_calls_the_camera_once_per_entry(workdir):
    nominal, hidden = optics(), optics(HIDDEN)
    calls = []

    def camera(phase, pupil):
        calls.append(pupil)
        assert phase.shape == (1, 24, 32)
        return 7.0 * holocl.view(phase, pupil, optics=hidden)[0]  # any exposure: [H, W] for one colour

    r = holocl.calibrate(optics=nominal, capture=camera, count=2, iterations=150, max_noll=6,
                         work_dir=str(workdir / "live"))
    assert len(calls) == 2 * 9 * 2 == len(r.captures)
    assert (workdir / "live" / "captures.json").exists()
    assert r.heldout_psnr_fitted[0] > r.heldout_psnr_nominal[0] + 10


def test_bad_calls_are_refused_before_any_work(workdir):
    nominal = optics()
    with pytest.raises(ValueError, match="expected a manifest or capture=fn"):
        holocl.calibrate(optics=nominal)
    with pytest.raises(ValueError, match="returned shape"):
        holocl.calibrate(optics=nominal, capture=lambda phase, pupil: np.zeros((3, 3)), count=1,
                         work_dir=str(workdir / "bad"))
    holocl.probes(nominal, str(workdir / "cal"), count=1)
    with pytest.raises(holocl.ArgumentError, match="unknown term 'lens'"):
        holocl.calibrate(str(workdir / "cal" / "captures.json"), nominal, fit="zernike,lens")


def test_example_runs(workdir):
    pytest.importorskip("torch")
    r = subprocess.run([sys.executable, str(EXAMPLE), "--size", "32x48", "--probes", "2", "--fit-iterations", "40",
                        "--iterations", "3"], capture_output=True, encoding="utf-8", errors="replace", timeout=600)
    assert r.returncode == 0, r.stderr
    assert "held-out PSNR" in r.stdout and "camera in the loop" in r.stdout
