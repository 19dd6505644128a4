"""The coherent model of holocl written independently in PyTorch, from docs/conventions.md and coherent.hpp:

    U = FFT2(e^{iφ_c})                                 (SLM in the top-left block of a 2× grid for padding 2)
    fy = k'/(M_r·pitch), fx = l'/(M_c·pitch)          fftfreq order, 1/mm
    bin (k, l) at (x, y) = (λ·f1·fx, λ·f1·fy) mm       in the Fourier plane
    P: disk of diameter d at (px, py); soft edge: cos²(π/2·t), t = clamp((ρ − (r − soft/2))/soft, 0, 1)
    H = exp(+i2πz·sqrt(1/λ² − f²)) minus its piston: φ_H = −2π·z·λ·f²/(1 + sqrt(1 − λ²f²)),
        0 for evanescent bins (λ²f² ≥ 1) and outside the band limit |f| < 1/(λ·sqrt((2·Δf·z)² + 1)) (z ≠ 0)
    I = |IFFT2(P·H·U)|²  (cropped to the SLM)
    L = (1/B)·Σ_j mean_{c,x} (s_c·I_j − T_j)²  = mse_loss over [B, C, H, W]

Autograd of this is the reference for holocl's hand-written adjoint (bindings/python/tests/test_gradients.py) and
the PyTorch peer of bench/peers/torch_slfh.py. It lives here, not in the tests, so both use one formulation. U is
computed once per phase and every pupil and channel goes through one batched ifft2, as a PyTorch user would write
it: that is 1 forward + B inverse FFTs per channel, and autograd's backward adds the same again (2B + 2 in all,
holocl's count), so the timing compares implementations rather than FFT counts.
"""
import math

import torch


def _freqs(m, pitch_mm, dtype):
    k = torch.arange(m, dtype=torch.int64)
    signed = torch.where(k < (m + 1) // 2, k, k - m)
    # the order of operations of kernels/spectrum.cl: k' / (m·pitch), in the working precision
    return signed.to(dtype) / (torch.tensor(float(m), dtype=dtype) * torch.tensor(pitch_mm, dtype=dtype))


def _complex(dtype):
    return torch.complex64 if dtype == torch.float32 else torch.complex128


def pupil_transfer(optics, pupil, c, dtype):
    """P·H for channel c on the computational grid, [M_r, M_c] complex."""
    mr, mc = optics.grid_rows, optics.grid_cols
    lam = torch.tensor(optics.wavelength_mm(c), dtype=dtype)
    f1 = torch.tensor(optics.f1_mm, dtype=dtype)
    fy = _freqs(mr, optics.pitch_mm, dtype)[:, None]
    fx = _freqs(mc, optics.pitch_mm, dtype)[None, :]
    X, Y = lam * f1 * fx, lam * f1 * fy
    rho = torch.sqrt((X - pupil.x) ** 2 + (Y - pupil.y) ** 2)
    r = 0.5 * pupil.d
    if pupil.soft_mm > 0:
        t = torch.clamp((rho - (r - 0.5 * pupil.soft_mm)) / pupil.soft_mm, 0, 1)
        p = torch.cos(0.5 * math.pi * t) ** 2
    else:
        p = (rho <= r).to(dtype)
    if pupil.z == 0:
        return p.to(_complex(dtype))
    z = pupil.z
    f2 = fx * fx + fy * fy
    q = lam * lam * f2
    bx = 2 * z / (mc * optics.pitch_mm)
    by = 2 * z / (mr * optics.pitch_mm)
    lim_x = 1 / (lam * math.sqrt(bx * bx + 1))
    lim_y = 1 / (lam * math.sqrt(by * by + 1))
    passed = (q < 1) & (fx.abs() < lim_x) & (fy.abs() < lim_y)
    phi = -2 * math.pi * z * lam * f2 / (1 + torch.sqrt(torch.clamp(1 - q, min=0)))
    a = torch.where(passed, p, torch.zeros_like(p))
    return torch.polar(a, phi)


def transfers(optics, pupils, dtype):
    """P·H of every pupil and channel, [B, C, M_r, M_c] complex; no gradient flows through it."""
    with torch.no_grad():
        return torch.stack([torch.stack([pupil_transfer(optics, p, c, dtype) for c in range(optics.channels)])
                            for p in pupils])


def spectrum(phase, optics):
    """U = FFT2 of the unit-amplitude field of a real phase [C, H, W], on the computational grid."""
    C, H, W = phase.shape
    field = torch.exp(1j * phase)
    if optics.padding == 2:
        field = torch.nn.functional.pad(field, (0, optics.grid_cols - W, 0, optics.grid_rows - H))
    return torch.fft.fft2(field)


def intensities(phase, optics, ph):
    """[B, C, H, W] intensities of a phase [C, H, W] through the transfers ph [B, C, M_r, M_c]."""
    C, H, W = phase.shape
    v = torch.fft.ifft2(ph * spectrum(phase, optics)[None])[..., :H, :W]
    return v.real ** 2 + v.imag ** 2


def intensity(phase, optics, pupil):
    """[C, H, W] intensity through `pupil` of a real phase tensor [C, H, W]."""
    return intensities(phase, optics, transfers(optics, [pupil], phase.dtype))[0]


def loss(phase, scale, pupils, targets, optics, ph=None):
    """L of coherent.hpp; targets [B, C, H, W]; ph: transfers(optics, pupils, dtype) if already made."""
    if ph is None:
        ph = transfers(optics, pupils, phase.dtype)
    I = intensities(phase, optics, ph)
    return torch.nn.functional.mse_loss(scale[None, :, None, None] * I, targets)
