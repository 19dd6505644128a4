"""loss_and_gradient: against central finite differences in double, and against PyTorch autograd of the same
model (tests/torch_model.py) on the same inputs, in float and in double."""
import numpy as np
import pytest

import holocl
from conftest import small_optics, worst_fd_error

SOFT = [
    holocl.Pupil(x=0.31, y=-0.17, z=0.0, d=3.1, soft_mm=0.6),
    holocl.Pupil(x=-0.93, y=0.55, z=7.3, d=2.2, soft_mm=0.5),
    holocl.Pupil(x=0.47, y=1.12, z=-5.9, d=1.7, soft_mm=0.4),
]
BINARY = [holocl.Pupil(x=0.123, y=-0.377, z=3.7, d=2.61), holocl.Pupil(x=-0.71, y=0.29, z=-2.3, d=1.93)]


def problem(rng, optics, pupils, dtype):
    C, H, W = optics.channels, optics.rows, optics.cols
    phase = rng.normal(0, np.pi, (C, H, W)).astype(dtype)
    targets = rng.random((len(pupils), C, H, W)).astype(dtype) * 0.8
    scale = list(rng.uniform(0.6, 1.4, C))
    return phase, scale, targets


@pytest.mark.parametrize("padding", [1, 2])
def test_gradient_against_finite_differences_in_double(rng, fp64, padding):
    o = small_optics(rows=16, cols=20, wavelengths=(633.0, 450.0), padding=padding)
    pupils = SOFT[:2] + BINARY[:1]
    phase, scale, targets = problem(rng, o, pupils, np.float64)
    r = holocl.loss_and_gradient(phase, scale, pupils, targets, optics=o)
    assert r.grad_phase.dtype == np.float64 and r.grad_phase.shape == phase.shape
    assert sum(r.pupil_loss) == pytest.approx(r.loss, rel=1e-12)

    def L(ph=phase, s=scale):
        return holocl.loss_and_gradient(ph, s, pupils, targets, optics=o).loss

    h = 1e-6
    points = [(0, 0, 0), (0, 7, 13), (1, 15, 19), (1, 3, 4), (0, 11, 2), (1, 8, 10)]
    worst = worst_fd_error(L, phase, r.grad_phase, points, h)
    assert worst < 1e-6, worst
    for c in range(o.channels):
        sp, sm = list(scale), list(scale)
        sp[c] += h
        sm[c] -= h
        fd = (L(phase, sp) - L(phase, sm)) / (2 * h)
        assert fd == pytest.approx(r.grad_scale[c], rel=1e-6, abs=1e-12)


def _compare_with_torch(rng, optics, pupils, np_dtype):
    torch = pytest.importorskip("torch")
    import torch_model

    phase, scale, targets = problem(rng, optics, pupils, np_dtype)
    r = holocl.loss_and_gradient(phase, scale, pupils, targets, optics=optics)
    tp = torch.from_numpy(phase.copy()).requires_grad_(True)
    ts = torch.tensor(scale, dtype=tp.dtype, requires_grad=True)
    loss = torch_model.loss(tp, ts, pupils, torch.from_numpy(targets), optics)
    loss.backward()
    g_ref = tp.grad.numpy().astype(np.float64)
    g = np.asarray(r.grad_phase, np.float64)
    grad_rel = np.linalg.norm(g - g_ref) / np.linalg.norm(g_ref)
    grad_max = np.abs(g - g_ref).max() / np.abs(g_ref).max()
    scale_rel = np.abs(np.array(r.grad_scale) - ts.grad.numpy()).max() / np.abs(ts.grad.numpy()).max()
    loss_rel = abs(r.loss - loss.item()) / loss.item()
    print(f"\n[torch {np.dtype(np_dtype).name}, padding {optics.padding}, B={len(pupils)}] loss {r.loss:.6g} "
          f"rel {loss_rel:.2e}; ∂L/∂φ rel L2 {grad_rel:.2e}, rel max {grad_max:.2e}; ∂L/∂s rel {scale_rel:.2e}")
    return loss_rel, grad_rel, grad_max, scale_rel


@pytest.mark.parametrize("padding", [1, 2])
def test_gradient_against_torch_autograd_float(rng, padding):
    o = small_optics(rows=48, cols=64, padding=padding)
    loss_rel, grad_rel, grad_max, scale_rel = _compare_with_torch(rng, o, SOFT, np.float32)
    assert loss_rel < 1e-4
    assert grad_rel < 1e-4 and grad_max < 1e-4
    assert scale_rel < 1e-4


@pytest.mark.parametrize("padding", [1, 2])
def test_gradient_against_torch_autograd_double(rng, fp64, padding):
    o = small_optics(rows=32, cols=40, padding=padding)
    loss_rel, grad_rel, grad_max, scale_rel = _compare_with_torch(rng, o, SOFT + BINARY, np.float64)
    assert loss_rel < 1e-10
    assert grad_rel < 1e-9 and grad_max < 1e-9
    assert scale_rel < 1e-10


def test_torch_model_intensity_matches_view(rng):
    """The forward model alone, through the public view() (float): the same physics in both."""
    torch = pytest.importorskip("torch")
    import torch_model

    o = small_optics(rows=48, cols=64, padding=2)
    phase = rng.normal(0, np.pi, (3, 48, 64)).astype(np.float32)
    for p in SOFT:
        ref = torch_model.intensity(torch.from_numpy(phase), o, p).numpy()
        got = holocl.view(phase, p, optics=o)
        assert np.abs(got - ref).max() < 1e-4 * np.abs(ref).max()


def test_pruned_evaluation_gives_the_same_gradient(rng, fp64):
    """Model.pruning (band-limited small grids per pupil) is exact: same L and ∂L/∂φ as the full grid."""
    o = small_optics(rows=64, cols=96)
    eb = o.eyebox_min_mm
    pupils = [holocl.Pupil(x=0.2 * eb, y=-0.1 * eb, z=4.0, d=eb / 8), holocl.Pupil(x=-0.3 * eb, z=-2.0, d=eb / 7)]
    phase, scale, targets = problem(rng, o, pupils, np.float64)
    full = holocl.Model(o, "double")
    pruned = holocl.Model(o, "double")
    pruned.pruning = True
    pruned.prune_max_fraction = 0.5  # a small grid: let every pupil whose band allows it prune
    assert pruned.pruning and not full.pruning
    a = full.loss_and_gradient(phase, scale, pupils, targets)
    b = pruned.loss_and_gradient(phase, scale, pupils, targets)
    assert a.pruned_pupils == 0 and b.pruned_pupils == len(pupils)
    assert b.loss == pytest.approx(a.loss, rel=1e-10)
    assert np.abs(b.grad_phase - a.grad_phase).max() < 1e-10 * np.abs(a.grad_phase).max()
    assert b.grad_scale == pytest.approx(a.grad_scale, rel=1e-10)


def test_pruning_switch_keeps_the_bar():
    m = holocl.Model(small_optics(rows=32, cols=48), "float")
    assert m.prune_max_fraction == pytest.approx(0.3)  # CoherentModel::default_prune_max_fraction
    m.prune_max_fraction = 0.45
    m.pruning = True
    m.pruning = False
    m.pruning = True
    assert m.pruning and m.prune_max_fraction == pytest.approx(0.45)
