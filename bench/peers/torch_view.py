#!/usr/bin/env python3
"""bench peers (torch_view): one optimization step of a PyTorch user's loop with holocl.torch.view as the model,
against the same loop in pure torch autograd (bench/peers/slfh_model.py), same inputs, same machine.

The step, in both: zero_grad → I = s·view(φ, B pupils) → L = mse_loss(I, T) (written in torch: holocl's fused
loss is not used) → L.backward() → torch.optim.Adam on φ and s. With holocl.torch.view the forward is
holocl's view (B + 1 FFTs per channel) and the backward holocl's view_vjp (2B + 2); pure torch: fft2 → P·H →
ifft2 → |.|² and autograd (2B + 2 in all, P·H rebuilt each step as SLFH draws new pupils). One warm-up, median of
the timed steps. Beside it: ∂L/∂φ of one step, holocl.torch.view (float32) against torch autograd (float32):
relative L2 ≤ 1e-4 passes.

    bench/peers/torch_view.py [--quick] [--out DIR] [--pupils 4] [--repeats N] [--rows N --cols N]

Writes torch_view.json and torch_view.md into DIR. Needs torch and the holocl extension on PYTHONPATH.
"""
import argparse
import os
import pathlib
import sys

import numpy as np

# torch's OpenMP threads spin after each op and take the cores holocl's PoCL device needs next: both loops run with
# PASSIVE (read when torch loads), recorded in the meta; set OMP_WAIT_POLICY yourself to time another policy.
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
import torch  # noqa: E402

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
import benchlib as bl  # noqa: E402
import slfh_model  # noqa: E402
from torch_slfh import problem  # noqa: E402


def make_step(kind, optics, B, seed=1):
    import holocl.torch as ht

    phase, scale, targets, pupils = problem(optics, B, seed)
    tp = torch.from_numpy(phase).clone().requires_grad_(True)
    ts = torch.tensor(scale, dtype=torch.float32, requires_grad=True)
    tt = torch.from_numpy(targets)
    opt = torch.optim.Adam([{"params": [tp], "lr": 0.1}, {"params": [ts], "lr": 1.0}], betas=(0.9, 0.999), eps=1e-8)

    def images():
        if kind == "holocl":
            return ht.view(tp, pupils, optics=optics)
        return slfh_model.intensities(tp, optics, slfh_model.transfers(optics, pupils, tp.dtype))

    def step(update=True):
        opt.zero_grad(set_to_none=True)
        loss = torch.nn.functional.mse_loss(ts[None, :, None, None] * images(), tt)
        loss.backward()
        if update:
            opt.step()
        return loss.item()

    return step, tp


def time_step(kind, optics, B, reps):
    step, _ = make_step(kind, optics, B)
    step()  # warm-up: kernels, plans, allocator
    ms = []
    c0 = bl.cpu_sample()
    for _ in range(reps):
        t0 = bl.now_ms()
        step()
        ms.append(bl.now_ms() - t0)
    return ms, bl.others_cpu_share(c0, bl.cpu_sample())


def compare_gradients(optics, B):
    out = {"pupils": B}
    grads, losses = {}, {}
    for kind in ("holocl", "torch"):
        step, tp = make_step(kind, optics, B, seed=7)
        losses[kind] = step(update=False)
        grads[kind] = tp.grad.double()
    g, ref = grads["holocl"], grads["torch"]
    out["grad_rel_l2"] = float((g - ref).norm() / ref.norm())
    out["grad_rel_max"] = float((g - ref).abs().max() / ref.abs().max())
    out["loss_rel"] = abs(losses["holocl"] - losses["torch"]) / losses["torch"]
    out["pass"] = out["grad_rel_l2"] <= 1e-4
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="540×960, 3 timed steps (default 1080×1920, 5)")
    ap.add_argument("--out", default=None, help="results folder (default: bench/results/<slug>)")
    ap.add_argument("--pupils", default="4")
    ap.add_argument("--repeats", type=int, default=None)
    ap.add_argument("--rows", type=int, default=None)
    ap.add_argument("--cols", type=int, default=None)
    ap.add_argument("--threads", type=int, default=os.cpu_count())
    ap.add_argument("--no-compare", action="store_true", help="skip the gradient comparison")
    a = ap.parse_args()
    import holocl

    rows = a.rows or (540 if a.quick else 1080)
    cols = a.cols or (960 if a.quick else 1920)
    reps = a.repeats or (3 if a.quick else 5)
    Bs = [int(x) for x in a.pupils.split(",")]
    torch.set_num_threads(a.threads)
    optics = holocl.Optics(rows=rows, cols=cols)
    out_dir = pathlib.Path(a.out) if a.out else \
        pathlib.Path(__file__).resolve().parents[1] / "results" / holocl.default_device().slug
    out_dir.mkdir(parents=True, exist_ok=True)
    m = bl.meta("torch_view", a.quick, torch_version=torch.__version__, torch_threads=torch.get_num_threads(),
                holocl_device=holocl.default_device().name,
                omp_wait_policy=os.environ.get("OMP_WAIT_POLICY"))
    C = optics.channels
    jrows, table, shares = [], [], []
    for B in Bs:
        res = {}
        for kind in ("holocl", "torch"):
            print(f"torch_view: {kind}, {rows}×{cols}×{C}, B = {B}, {reps} steps", file=sys.stderr, flush=True)
            ms, share = time_step(kind, optics, B, reps)
            shares.append(share)
            res[kind] = {**bl.stats(ms), "others_cpu_share": share}
            jrows.append({"impl": "holocl.torch.view" if kind == "holocl" else "pytorch-cpu", "pupils": B,
                          "rows": rows, "cols": cols, "channels": C, **res[kind]})
        ratio = res["holocl"]["median_ms"] / res["torch"]["median_ms"]
        jrows[-2]["ratio_to_torch"] = ratio
        table.append([B, bl.fmt(res["holocl"]["median_ms"] / 1e3), bl.fmt(res["torch"]["median_ms"] / 1e3),
                      bl.fmt(ratio, 3), "yes" if ratio <= 0.25 else "no", reps,
                      f"{bl.percent(res['holocl']['others_cpu_share'])} / {bl.percent(res['torch']['others_cpu_share'])}"])
    grad = None
    if not a.no_compare:
        print(f"torch_view: gradient comparison, B = {max(Bs)}", file=sys.stderr, flush=True)
        grad = compare_gradients(optics, max(Bs))
    m["load_average_1min_end"] = os.getloadavg()[0]
    bl.write_json(out_dir / "torch_view.json", {"bench": "torch_view", "schema": 1, "meta": m, "rows": jrows,
                                                "gradient": grad, "goal_ratio": 0.25})
    md = [f"## A PyTorch user's step with holocl.torch.view at {rows}×{cols}×{C} (bench/peers/torch_view.py)\n\n",
          f"Host: {m['host_cpu']}, {m['host_threads']} threads; PyTorch {torch.__version__} on the CPU with "
          f"{torch.get_num_threads()} threads (OMP_WAIT_POLICY {m['omp_wait_policy'] or 'unset'}); holocl on "
          f"{m['holocl_device']}.\n\n",
          "One step = `zero_grad` → I = s·view(φ, B pupils) → `mse_loss(I, T)` in torch → `backward()` → "
          "`torch.optim.Adam` on φ and s. holocl: `holocl.torch.view` (forward `view`, backward `view_vjp`, "
          "(B + 1) + (2B + 2) FFTs per channel); PyTorch: `bench/peers/slfh_model.py` under autograd "
          f"((2B + 2) FFTs per channel). Median of {reps} steps after one warm-up. Goal: ≤ 0.25× PyTorch.\n\n",
          bl.load_note(shares),
          bl.md_table(["B", "holocl.torch.view s/step", "PyTorch s/step", "holocl / PyTorch", "≤ 0.25×", "runs",
                       "others' CPU (holocl / PyTorch)"], table)]
    if grad:
        md.append(f"\n**Gradient beside it** (B = {grad['pupils']}, one step's ∂L/∂φ on the same inputs, float32): "
                  f"holocl.torch.view vs PyTorch autograd relative L2 {grad['grad_rel_l2']:.2e} "
                  f"({'PASS' if grad['pass'] else 'FAIL'}, bound 1e-4), relative max {grad['grad_rel_max']:.2e}, "
                  f"loss relative {grad['loss_rel']:.2e}.\n")
    bl.atomic_write(out_dir / "torch_view.md", "".join(md))
    print("".join(md))
    print(f"wrote {out_dir}/torch_view.json and torch_view.md")
    return 0 if (grad is None or grad["pass"]) else 1


if __name__ == "__main__":
    sys.exit(main())
