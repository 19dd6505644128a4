"""The example runs end to end (tiny size) and writes its figure."""
import os
import pathlib
import subprocess
import sys

import pytest

EXAMPLE = pathlib.Path(__file__).resolve().parents[1] / "examples" / "optimize_scene.py"


def test_optimize_scene_example_writes_a_png(workdir):
    pytest.importorskip("matplotlib")
    out = workdir / "figure.png"
    env = dict(os.environ, MPLBACKEND="Agg")
    r = subprocess.run([sys.executable, str(EXAMPLE), "--size", "48x64", "--views", "3", "--iterations", "3",
                        "--pupils", "1", "--out", str(out)], capture_output=True, encoding="utf-8", errors="replace",
                       env=env, timeout=600)
    assert r.returncode == 0, r.stderr
    assert "stopped after 3 iterations" in r.stdout
    assert out.stat().st_size > 1000 and out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_torch_perceptual_example_runs():
    pytest.importorskip("torch")
    example = EXAMPLE.parent / "torch_perceptual.py"
    r = subprocess.run([sys.executable, str(example), "--size", "48x64", "--iterations", "3"], capture_output=True,
                       encoding="utf-8", errors="replace", timeout=600)
    assert r.returncode == 0, r.stderr
    assert "3 steps of B = 4 at 48×64×3" in r.stdout and "held-out pupils: PSNR" in r.stdout
