#!/usr/bin/env python3
"""Optimize an SLM phase for a built-in scene with SLFH and show targets beside the simulated views.

    python3 bindings/python/examples/optimize_scene.py [--scene layers] [--size 216x384] [--iterations 200]

Press Ctrl-C to stop early: the optimizer returns the phase reached so far and the figures are still drawn.
Without a display (no $DISPLAY / $WAYLAND_DISPLAY) or with --out, the figure is written to a PNG instead.
"""
import argparse
import os
import sys
import time

import numpy as np


def parse_size(text):
    rows, cols = text.lower().replace("×", "x").split("x")
    return int(rows), int(cols)


def display_image(intensity, scale, peak):
    """[C, H, W] linear intensity × per-channel scale, divided by the target's peak, clipped, sRGB-encoded, HWC."""
    a = np.clip(np.asarray(intensity, np.float64) * np.asarray(scale)[:, None, None] / peak, 0, 1)
    a = np.where(a <= 0.0031308, 12.92 * a, 1.055 * a ** (1 / 2.4) - 0.055)
    return a.transpose(1, 2, 0) if a.shape[0] == 3 else a[0]


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scene", default="layers", help="built-in scene (holocl.builtin_scenes())")
    ap.add_argument("--size", default="216x384", type=parse_size, help="SLM and light-field pixels, HxW")
    ap.add_argument("--views", default=5, type=int, help="light-field views per axis")
    ap.add_argument("--iterations", default=200, type=int)
    ap.add_argument("--pupils", default=4, type=int, help="B: random pupils per iteration")
    ap.add_argument("--method", default="slfh", choices=["slfh", "focal-stack", "stft"])
    ap.add_argument("--seed", default=1, type=int)
    ap.add_argument("--device", default=None, help="OpenCL device filter (default: $HOLOCL_DEVICE, GPU, CPU)")
    ap.add_argument("--out", default=None, help="write the figure to this PNG instead of showing it")
    args = ap.parse_args()

    headless = args.out is not None or not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
    import matplotlib

    if headless:
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    import holocl

    rows, cols = args.size
    optics = holocl.Optics(rows=rows, cols=cols)  # the prototype's pitch, f1 and wavelengths on a smaller SLM
    lf = holocl.scene(args.scene, args.views, optics=optics, seed=args.seed)
    print(f"{lf} on {holocl.default_device() if args.device is None else args.device}")

    t0 = time.perf_counter()

    def progress(rec, scale):
        if rec.iteration % 10 == 0 or rec.iteration == 1:
            psnr = "" if np.isnan(rec.probe_psnr) else f", probe PSNR {rec.probe_psnr:.2f} dB"
            print(f"  iteration {rec.iteration:4d}: loss {rec.loss:.5f}{psnr} ({time.perf_counter() - t0:.1f} s)",
                  flush=True)

    res = holocl.optimize(lf, optics, method=args.method, iterations=args.iterations, pupils=args.pupils,
                          seed=args.seed, probe_every=10, callback=progress, device=args.device)
    print(f"stopped after {res.iterations} iterations ({res.stop_reason}); scale {np.round(res.scale, 3).tolist()}")

    # Pupils to look through: the centred half-eyebox pupil focused near, mid and far, and a small off-axis one.
    eb = optics.eyebox_min_mm
    looks = [
        ("centre, z = 2 mm", holocl.Pupil(z=2, d=eb / 2)),
        ("centre, z = 10 mm", holocl.Pupil(z=10, d=eb / 2)),
        ("centre, z = 18 mm", holocl.Pupil(z=18, d=eb / 2)),
        ("off-axis, z = 6 mm", holocl.Pupil(x=eb / 4, y=-eb / 5, z=6, d=eb / 6)),
    ]
    fig, axes = plt.subplots(len(looks), 2, figsize=(9, 2.4 * len(looks) + 0.6), squeeze=False)
    for row, (title, pupil) in enumerate(looks):
        target = res.optimizer.target(pupil)
        seen = res.optimizer.view(pupil)
        m = holocl.compare(seen, target, res.scale)
        peak = float(target.max())
        axes[row, 0].imshow(display_image(target, np.ones(len(res.scale)), peak), cmap="gray")
        axes[row, 0].set_title(f"target: {title}", fontsize=9)
        axes[row, 1].imshow(display_image(seen, res.scale, peak), cmap="gray")
        axes[row, 1].set_title(f"simulated: PSNR {m.psnr:.1f} dB, SSIM {m.ssim:.3f}", fontsize=9)
        for ax in axes[row]:
            ax.axis("off")
    fig.suptitle(f"{args.scene}: {args.method}, {res.iterations} iterations, B = {args.pupils}, "
                 f"{rows}×{cols}", fontsize=10)
    fig.tight_layout()

    if headless:
        out = args.out or f"optimize_{args.scene}.png"
        fig.savefig(out, dpi=110)
        print(f"wrote {out}")
    else:
        plt.show()
    return 0


if __name__ == "__main__":
    sys.exit(main())
