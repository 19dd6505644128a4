#!/usr/bin/env python3
"""Optimize an SLM phase with holocl's model inside PyTorch, under a loss holocl does not have: L1 plus an SSIM
term, both written in torch. holocl.torch.view gives the images (its backward is holocl's adjoint, view_vjp);
the loss, the per-channel scale and the optimizer are plain torch.

    python3 bindings/python/examples/torch_perceptual.py [--size 96x128] [--iterations 60] [--pupils 4]

Prints the loss every few steps and the PSNR/SSIM (holocl.compare) of a few held-out pupils before and after.
"""
import argparse
import os
import time

# torch's OpenMP threads spin after each operation and take the cores that holocl's CPU device (PoCL) needs next;
# PASSIVE makes them sleep (read when torch loads, so set it before the import).
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
import torch  # noqa: E402
import torch.nn.functional as F  # noqa: E402

import holocl  # noqa: E402
import holocl.torch as ht  # noqa: E402


def gaussian_window(size=11, sigma=1.5, dtype=torch.float32):
    x = torch.arange(size, dtype=dtype) - (size - 1) / 2
    g = torch.exp(-x * x / (2 * sigma * sigma))
    g = g / g.sum()
    return (g[:, None] * g[None, :])[None, None]


def ssim(a, b, window, c1=0.01 ** 2, c2=0.03 ** 2):
    """Mean SSIM of images [N, C, H, W] with values ~[0, 1] (Gaussian 11×11 window, valid region)."""
    N, C, H, W = a.shape
    x, y = a.reshape(N * C, 1, H, W), b.reshape(N * C, 1, H, W)
    mx, my = F.conv2d(x, window), F.conv2d(y, window)
    sxx = F.conv2d(x * x, window) - mx * mx
    syy = F.conv2d(y * y, window) - my * my
    sxy = F.conv2d(x * y, window) - mx * my
    s = ((2 * mx * my + c1) * (2 * sxy + c2)) / ((mx * mx + my * my + c1) * (sxx + syy + c2))
    return s.mean()


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--size", default="96x128", help="SLM and light-field pixels, HxW")
    ap.add_argument("--scene", default="layers")
    ap.add_argument("--iterations", type=int, default=60)
    ap.add_argument("--pupils", type=int, default=4, help="B: random pupils per step")
    ap.add_argument("--ssim-weight", type=float, default=0.5)
    ap.add_argument("--lr", type=float, default=0.1)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--torch-threads", type=int, default=0, help="torch.set_num_threads (0: leave it)")
    a = ap.parse_args()
    rows, cols = (int(v) for v in a.size.lower().replace("×", "x").split("x"))

    optics = holocl.Optics(rows=rows, cols=cols, f1_mm=100.0)
    lf = holocl.scene(a.scene, 3, optics=optics, seed=a.seed)
    refocuser = holocl.Refocuser(lf, optics)
    sampler = holocl.PupilSampler(optics, holocl.SamplerSettings(), a.seed)
    held_out = holocl.PupilSampler(optics, holocl.SamplerSettings(), a.seed + 1000).sample(4)
    window = gaussian_window()

    if a.torch_threads:
        torch.set_num_threads(a.torch_threads)
    torch.manual_seed(a.seed)
    phase = (torch.rand(optics.channels, rows, cols) * 2 * torch.pi - torch.pi).requires_grad_(True)
    scale = torch.ones(optics.channels, requires_grad=True)
    opt = torch.optim.Adam([{"params": [phase], "lr": a.lr}, {"params": [scale], "lr": 1.0}])

    def quality(pupils):
        with torch.no_grad():
            I = ht.view(phase, pupils, optics=optics)
        T = refocuser.refocus_many(pupils)
        ms = [holocl.compare(I[j].numpy(), T[j], scale.detach().tolist()) for j in range(len(pupils))]
        return sum(m.psnr for m in ms) / len(ms), sum(m.ssim for m in ms) / len(ms)

    p0, s0 = quality(held_out)
    t0 = time.perf_counter()
    for it in range(a.iterations):
        pupils = sampler.sample(a.pupils)
        targets = torch.from_numpy(refocuser.refocus_many(pupils))  # no gradient: the light field is fixed
        peak = targets.amax().clamp_min(1e-6)
        I = scale[None, :, None, None] * ht.view(phase, pupils, optics=optics)
        l1 = (I - targets).abs().mean() / peak
        s = ssim((I / peak).clamp(0, 1), targets / peak, window)
        loss = l1 + a.ssim_weight * (1 - s)
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        if it % 10 == 0 or it == a.iterations - 1:
            print(f"step {it:4d}: loss {loss.item():.4f} (L1 {l1.item():.4f}, SSIM {s.item():.4f})", flush=True)
    dt = time.perf_counter() - t0
    p1, s1 = quality(held_out)
    print(f"held-out pupils: PSNR {p0:.2f} → {p1:.2f} dB, SSIM {s0:.3f} → {s1:.3f}")
    print(f"{a.iterations} steps of B = {a.pupils} at {rows}×{cols}×{optics.channels} in {dt:.1f} s "
          f"({1e3 * dt / max(1, a.iterations):.0f} ms/step)")


if __name__ == "__main__":
    main()
