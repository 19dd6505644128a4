#!/usr/bin/env python3
"""bench/calibrate.py: the display fit (docs/calibration.md) against hidden displays, driving the CLI
(`holocl probes`, `holocl capture`, `holocl calibrate`, `holocl optimize`, `holocl evaluate`). Writes calibrate.md
and calibrate.json into the results folder.

    bench/calibrate.py [--quick] [--out DIR] [--cli PATH] [--size HxW] [--trials N] [--counts 4,12]
                       [--photons 1000] [--iterations 300] [--opt-iterations N] [--frames 1,8]
                       [--map-case 0|1] [--map-only] [--register-case 0|1] [--register-only]

Per trial a hidden truth is drawn (seed = trial) for three colours within the stated ranges: Zernike 2–11 each
uniform in ±0.8 waves times a random magnitude in [0, 1] (so 0–0.8 waves per term), zero order |c| ≤ 0.2 at a
random phase, a Gaussian beam of waist 0.7–2× the SLM's half-diagonal centred within ±0.2 of it, and pupil offsets
within ±0.4 mm. The focus offset is left at 0: it is the same phase as Z4 (docs/calibration.md, "What cannot be
told apart"). Then:
  1. recovery: the largest |fitted − true| per colour of the Zernike coefficients (Noll 2–15, the fit's range), the
     zero order, the pupil offsets, and the waist's relative error, from the largest --counts;
  2. held-out prediction PSNR under the nominal (ideal) model, the fitted one, and the truth itself (the noise
     floor: `calibrate --fit none --optics truth.json`);
  3. calibration time and peak RSS against the number of captures (each count of probes × 18 captures);
  4. display quality through the truth: `layers` optimized with the nominal, fitted and true optics at each K of
     --frames, each phase scored through the truth (`holocl evaluate --optics truth.json`, random family psnr_ls).

  5. a truth outside the parametric family (--map-case 1): the trial's display plus Noll 16–21 (0.1–0.25 waves
     each) and an 8 × 8 Fourier map of vignetting (amplitude 1 at the centre to 0.6 at the corners) and a phase
     bump; held-out PSNR of the parametric fit alone against the parametric fit plus an 8 × 8 map (`--fit …,map`).

  6. a camera off the SLM's grid (--register-case 1): a placement drawn per trial (scale 0.95–1.1, ±2°, ±1 %
     shear, 3–8 px shift, a frame 6 px wider than the image), `probes --pattern dots`, `capture --warp`,
     `calibrate --register`: dots matched, the homography's RMS and shape error, held-out PSNR against the truth
     through the same registration and on the SLM's grid, the Zernike 4–15 error.

--quick: 68×120, one trial, counts 4,12, 200 iterations, K = 1 only, 60 optimizer iterations.
Default: 270×480, one trial, counts 4,12, 300 iterations, K ∈ {1, 8}, 150 optimizer iterations.
Raw runs go to DIR/raw/calibrate/ (ignored by git).
"""

import argparse
import json
import math
import os
import random
import subprocess
import sys
import time
import types

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "peers"))
import benchlib as bl  # noqa: E402


def draw_truth(seed, rows, cols, pitch_um=8.0):
    rng = random.Random(seed)
    half_diag = 0.5 * pitch_um * 1e-3 * math.hypot(rows, cols)
    display = {"zernike_waves": [], "zero_order": [], "illumination": [], "pupil_offset_mm": []}
    for _ in range(3):
        display["zernike_waves"].append({str(j): round(rng.uniform(-0.8, 0.8) * rng.random(), 4) for j in range(2, 12)})
        r, a = 0.2 * rng.random(), rng.uniform(0, 2 * math.pi)
        display["zero_order"].append([round(r * math.cos(a), 4), round(r * math.sin(a), 4)])
        display["illumination"].append(
            {
                "x_mm": round(rng.uniform(-0.2, 0.2) * half_diag, 4),
                "y_mm": round(rng.uniform(-0.2, 0.2) * half_diag, 4),
                "waist_mm": round(rng.uniform(0.7, 2.0) * half_diag, 4),
            }
        )
        display["pupil_offset_mm"].append([round(rng.uniform(-0.4, 0.4), 4), round(rng.uniform(-0.4, 0.4), 4)])
    return {"slm": {"rows": rows, "cols": cols}, "display": display}


def run(cmd, log, usage=None):
    """Runs cmd with its output in log; returns the wall time. `usage` (a list) receives the child's own peak RSS in
    MiB (os.wait4: that process alone, not the largest of every child so far)."""
    t0 = time.time()
    with open(log, "w") as f:
        proc = subprocess.Popen(cmd, stdout=f, stderr=subprocess.STDOUT)
        _, status, rusage = os.wait4(proc.pid, 0)
        proc.returncode = os.waitstatus_to_exitcode(status)
    if proc.returncode != 0:
        raise subprocess.CalledProcessError(proc.returncode, cmd)
    if usage is not None:
        usage.append(rusage.ru_maxrss / 1024.0)
    return time.time() - t0


def recovery(fitted, truth):
    out = []
    for c in range(3):
        fz = {int(k): v for k, v in fitted["zernike_waves"][c].items()}
        tz = {int(k): v for k, v in truth["zernike_waves"][c].items()}
        zern = max(abs(fz.get(j, 0.0) - tz.get(j, 0.0)) for j in range(2, 16))
        fc, tc = fitted["zero_order"][c], truth["zero_order"][c]
        zero = math.hypot(fc[0] - tc[0], fc[1] - tc[1])
        fo, to = fitted["pupil_offset_mm"][c], truth["pupil_offset_mm"][c]
        offset = max(abs(fo[0] - to[0]), abs(fo[1] - to[1]))
        waist = abs(fitted["illumination"][c]["waist_mm"] / truth["illumination"][c]["waist_mm"] - 1)
        out.append({"zernike_waves": zern, "zero_order": zero, "offset_mm": offset, "waist_rel": waist})
    return out


def random_psnr_ls(path):
    d = json.load(open(path))
    vals = [p["psnr_ls"] for p in d["pupils"] if p["family"] == "random"]
    return sum(vals) / len(vals)


def write_truth_map(path, grid=8):
    """An 8 × 8 RGB Fourier map: vignetting to 0.6 at the corners, a 1 rad phase bump off centre."""
    import numpy as np
    import OpenEXR

    u = (np.arange(grid) + 0.5) / grid - 0.5
    X, Y = np.meshgrid(u, u)
    amp = (1 - 0.8 * (X * X + Y * Y)).astype(np.float32)
    phase = np.exp(-((X - 0.15) ** 2 + (Y + 0.1) ** 2) / 0.04).astype(np.float32)
    ch = {}
    for c in "RGB":
        ch[c + ".amplitude"] = amp.copy()
        ch[c + ".phase"] = phase.copy()
    OpenEXR.File({"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}, ch).write(path)


def map_case(cli, d, truth, nominal_path, iterations, photons, seed):
    """Held-out PSNR per colour of the parametric fit and of the fit with the free-form map, for a truth with a
    Fourier map and aberrations beyond Noll 15."""
    rng = random.Random(seed + 100)
    t = json.loads(json.dumps(truth))
    for c in range(3):
        for j in range(16, 22):
            t["display"]["zernike_waves"][c][str(j)] = round(rng.choice([-1, 1]) * rng.uniform(0.1, 0.25), 4)
    os.makedirs(d, exist_ok=True)
    write_truth_map(os.path.join(d, "truth_map.exr"))
    t["display"]["fourier_map_file"] = "truth_map.exr"
    tpath = os.path.join(d, "truth.json")
    json.dump(t, open(tpath, "w"), indent=1)
    cal = os.path.join(d, "cal")
    run([cli, "probes", "--optics", nominal_path, "--out", cal], os.path.join(d, "probes.log"))
    run(
        [
            cli,
            "capture",
            "--optics",
            tpath,
            "--manifest",
            os.path.join(cal, "captures.json"),
            "--photons",
            str(photons),
        ],
        os.path.join(d, "capture.log"),
    )
    out = {}
    for name, fit in (
        ("parametric", "zernike,zero-order,illumination,offset"),
        ("with_map", "zernike,zero-order,illumination,offset,map"),
    ):
        fd = os.path.join(d, name)
        os.makedirs(fd, exist_ok=True)
        secs = run(
            [
                cli,
                "calibrate",
                "--manifest",
                os.path.join(cal, "captures.json"),
                "--optics",
                nominal_path,
                "--fit",
                fit,
                "--iterations",
                str(iterations),
                "--out",
                os.path.join(fd, "fitted.json"),
            ],
            os.path.join(fd, "calibrate.log"),
        )
        rep = json.load(open(os.path.join(fd, "calibration.json")))
        out[name] = {"heldout_db": [ch["heldout_psnr_fitted_db"] for ch in rep["channels"]], "seconds": secs}
        out["nominal_db"] = [ch["heldout_psnr_nominal_db"] for ch in rep["channels"]]
    return out


def draw_warp(seed, rows, cols):
    """A camera placement: scale 0.95–1.1, turned by up to ±2°, sheared by up to ±1 %, shifted by 3–8 px, and a
    camera frame that holds the whole image with 6 px to spare."""
    rng = random.Random(seed + 200)
    s, th, sh = rng.uniform(0.95, 1.1), math.radians(rng.uniform(-2, 2)), rng.uniform(-0.01, 0.01)
    a, b = s * math.cos(th), s * math.sin(th)
    h = [a, -b + sh, rng.uniform(3, 8), b, a, rng.uniform(3, 8), 0.0, 0.0, 1.0]
    corners = [(x, y) for x in (0, cols - 1) for y in (0, rows - 1)]
    us = [h[0] * x + h[1] * y + h[2] for x, y in corners]
    vs = [h[3] * x + h[4] * y + h[5] for x, y in corners]
    shift_u, shift_v = 6 - min(us), 6 - min(vs)
    h[2] += shift_u
    h[5] += shift_v
    return [round(v, 6) for v in h], int(math.ceil(max(vs) + shift_v + 6)), int(math.ceil(max(us) + shift_u + 6))


def register_case(cli, d, truth, nominal_path, iterations, photons, seed, probes):
    """The same display seen by a camera off the SLM's grid: registered and fitted (`probes --pattern dots`,
    `capture --warp`, `calibrate --register`), against the truth seen through the same registration (its Z2/Z3 moved
    by the global shift the registration took for the camera's) and the truth on the SLM's grid."""
    os.makedirs(d, exist_ok=True)
    rows, cols = truth["slm"]["rows"], truth["slm"]["cols"]
    warp, cam_rows, cam_cols = draw_warp(seed, rows, cols)
    tpath = os.path.join(d, "truth.json")
    json.dump(truth, open(tpath, "w"), indent=1)
    out = {"warp": warp, "camera": [cam_rows, cam_cols]}
    placed = ["--warp", ",".join(str(v) for v in warp), "--camera-size", f"{cam_rows}x{cam_cols}"]
    for name, extra in (("camera", placed), ("slm_grid", [])):
        cal = os.path.join(d, "cal_" + name)
        run(
            [cli, "probes", "--optics", nominal_path, "--count", str(probes), "--pattern", "dots", "--out", cal],
            os.path.join(d, f"probes_{name}.log"),
        )
        manifest = os.path.join(cal, "captures.json")
        cmd = [cli, "capture", "--optics", tpath, "--manifest", manifest, "--photons", str(photons)]
        run(cmd + extra, os.path.join(d, f"capture_{name}.log"))
        out[name + "_manifest"] = manifest
    fd = os.path.join(d, "fit")
    os.makedirs(fd, exist_ok=True)
    cmd = [cli, "calibrate", "--manifest", out["camera_manifest"], "--optics", nominal_path, "--register"]
    secs = run(
        cmd + ["--iterations", str(iterations), "--out", os.path.join(fd, "fitted.json")],
        os.path.join(fd, "calibrate.log"),
    )
    rep = json.load(open(os.path.join(fd, "calibration.json")))
    reg = rep["registration"]
    h = reg["homography"]

    # The homography's shape against the warp's: each model corner's image relative to the first corner's.
    def image(m, x, y):
        w = m[6] * x + m[7] * y + m[8]
        return ((m[0] * x + m[1] * y + m[2]) / w, (m[3] * x + m[4] * y + m[5]) / w)

    o_h, o_w = image(h, 0, 0), image(warp, 0, 0)
    shape = 0.0
    for x, y in [(cols - 1, 0), (0, rows - 1), (cols - 1, rows - 1)]:
        ph, pw = image(h, x, y), image(warp, x, y)
        shape = max(shape, math.hypot(ph[0] - o_h[0] - (pw[0] - o_w[0]), ph[1] - o_h[1] - (pw[1] - o_w[1])))
    # The global shift δ (model pixels) the registration took for the camera's: H(p) = W(p + δ) at the centre.
    a, b, c_, e = warp[0], warp[1], warp[3], warp[4]
    m_h, m_w = image(h, (cols - 1) / 2, (rows - 1) / 2), image(warp, (cols - 1) / 2, (rows - 1) / 2)
    du, dv = m_h[0] - m_w[0], m_h[1] - m_w[1]
    det = a * e - b * c_
    dx, dy = (e * du - b * dv) / det, (a * dv - c_ * du) / det
    seen = json.loads(json.dumps(truth))
    # A tilt of a waves of Z2 (Z3) moves the image by −2√2·a px along columns (rows): the registration's shift δ is
    # undone by δ/(2√2) more.
    for z in seen["display"]["zernike_waves"]:
        z["2"] = z.get("2", 0.0) + dx / (2 * math.sqrt(2))
        z["3"] = z.get("3", 0.0) + dy / (2 * math.sqrt(2))
    spath = os.path.join(d, "truth_registered.json")
    json.dump(seen, open(spath, "w"), indent=1)
    floors = {}
    for name, manifest, optics, flag in (
        ("registered", out["camera_manifest"], spath, ["--register"]),
        ("slm_grid", out["slm_grid_manifest"], tpath, []),
    ):
        fl = os.path.join(d, "floor_" + name)
        os.makedirs(fl, exist_ok=True)
        cmd = [cli, "calibrate", "--manifest", manifest, "--optics", optics, "--fit", "none", "--out"]
        run(cmd + [os.path.join(fl, "fitted.json")] + flag, os.path.join(fl, "calibrate.log"))
        rep_floor = json.load(open(os.path.join(fl, "calibration.json")))
        floors[name] = [ch["heldout_psnr_fitted_db"] for ch in rep_floor["channels"]]
    fitted = json.load(open(os.path.join(fd, "fitted.json")))["display"]
    zern = []
    for c in range(3):
        fz = {int(k): v for k, v in fitted["zernike_waves"][c].items()}
        tz = {int(k): v for k, v in truth["display"]["zernike_waves"][c].items()}
        zern.append(max(abs(fz.get(j, 0.0) - tz.get(j, 0.0)) for j in range(4, 16)))
    out.update(
        {
            "dots": reg["dots"],
            "matched": reg["matched"],
            "rms_px": reg["rms_px"],
            "shape_px": shape,
            "shift_px": [dx, dy],
            "nominal_db": [ch["heldout_psnr_nominal_db"] for ch in rep["channels"]],
            "fitted_db": [ch["heldout_psnr_fitted_db"] for ch in rep["channels"]],
            "truth_registered_db": floors["registered"],
            "truth_slm_grid_db": floors["slm_grid"],
            "zernike_4_15_error": zern,
            "seconds": secs,
        }
    )
    return out


def case_table(trials, key, title, header, row):
    """The lines of one optional case's table: `title`, the `header` columns, and row(trial, case) per trial that
    ran it."""
    ran = [(tr, tr.get(key)) for tr in trials if tr.get(key)]
    if not ran:
        return []
    lines = ["", title, "", "| " + " | ".join(header) + " |", "|" + " --- |" * len(header)]
    return lines + ["| " + " | ".join(row(tr, case)) + " |" for tr, case in ran]


def dbs(values, fmt="{:.2f}"):
    return " / ".join(fmt.format(v) for v in values)


def register_table(trials):
    return case_table(
        trials,
        "register_case",
        "A camera off the SLM's grid (`calibrate --register`): the warp drawn per trial, held-out PSNR (dB, "
        "R / G / B), the largest Zernike 4–15 error (waves; Z2/Z3 are relative to the camera):",
        [
            "trial",
            "camera",
            "dots matched",
            "RMS (px)",
            "shape error (px)",
            "nominal",
            "registered fit",
            "truth, registered",
            "truth, SLM grid",
            "Zernike 4–15",
            "seconds",
        ],
        lambda tr, rc: [
            str(tr["trial"]),
            f"{rc['camera'][0]}×{rc['camera'][1]}",
            f"{rc['matched']}/{rc['dots']}",
            f"{rc['rms_px']:.3f}",
            f"{rc['shape_px']:.3f}",
            dbs(rc["nominal_db"]),
            dbs(rc["fitted_db"]),
            dbs(rc["truth_registered_db"]),
            dbs(rc["truth_slm_grid_db"]),
            dbs(rc["zernike_4_15_error"], "{:.1e}"),
            f"{rc['seconds']:.0f}",
        ],
    )


def map_table(trials):
    return case_table(
        trials,
        "map_case",
        "A truth outside the parametric family (an 8 × 8 Fourier map and Noll 16–21): held-out PSNR (dB, R / G / B)",
        ["trial", "nominal", "parametric fit", "with the 8 × 8 map", "seconds (map fit)"],
        lambda tr, mc: [
            str(tr["trial"]),
            dbs(mc["nominal_db"]),
            dbs(mc["parametric"]["heldout_db"]),
            dbs(mc["with_map"]["heldout_db"]),
            f"{mc['with_map']['seconds']:.0f}",
        ],
    )


def calibrate_counts(cli, d, cal, nominal_path, counts, iterations):
    """Calibrate from the first n probes' captures for each n of counts: per n the time, peak RSS and held-out PSNRs,
    and the fitted optics of the largest n."""
    full = json.load(open(os.path.join(cal, "captures.json")))
    per_probe = len(full["captures"]) // max(counts)
    timing, fitted_path = [], None
    for n in counts:
        sub = os.path.join(cal, f"captures_{n}.json")
        json.dump({"captures": full["captures"][: n * per_probe]}, open(sub, "w"))
        fit_dir = os.path.join(d, f"fit_{n}")
        os.makedirs(fit_dir, exist_ok=True)
        rss = []
        fitted_path = os.path.join(fit_dir, "fitted.json")
        cmd = [cli, "calibrate", "--manifest", sub, "--optics", nominal_path, "--iterations", str(iterations)]
        secs = run(cmd + ["--out", fitted_path], os.path.join(fit_dir, "calibrate.log"), rss)
        rep = json.load(open(os.path.join(fit_dir, "calibration.json")))
        timing.append(
            {
                "captures": n * per_probe,
                "seconds": secs,
                "peak_rss_mib": rss[0],
                "heldout_nominal_db": [ch["heldout_psnr_nominal_db"] for ch in rep["channels"]],
                "heldout_fitted_db": [ch["heldout_psnr_fitted_db"] for ch in rep["channels"]],
            }
        )
    return timing, fitted_path


def display_quality(cli, d, paths, fitted_path, frames, opt_iterations):
    """`layers` optimized for the nominal, fitted and true optics at each K, each scored through the truth."""
    quality = []
    for k in frames:
        row = {"frames": k}
        for name, optics in (("nominal", paths["nominal"]), ("fitted", fitted_path), ("truth", paths["truth"])):
            od = os.path.join(d, f"opt_{name}_K{k}")
            cmd = [cli, "optimize", "--builtin", "layers", "--optics", optics, "--frames", str(k), "--iterations"]
            run(cmd + [str(opt_iterations), "--out", od], os.path.join(d, f"opt_{name}_K{k}.log"))
            ev = os.path.join(od, "through_truth.json")
            cmd = [cli, "evaluate", "--phase", os.path.join(od, "phase.exr"), "--builtin", "layers", "--optics"]
            run(cmd + [paths["truth"], "--out", ev], ev + ".log")
            row[name] = random_psnr_ls(ev)
        quality.append(row)
    return quality


def configure():
    """The run's arguments and settings (the defaults of --quick or the full run) and its folders."""
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--out", default=None)
    ap.add_argument("--cli", default=None)
    ap.add_argument("--size", default=None)
    ap.add_argument("--trials", type=int, default=1)
    ap.add_argument("--counts", default="4,12")
    ap.add_argument("--photons", type=float, default=1000)
    ap.add_argument("--iterations", type=int, default=None)
    ap.add_argument("--opt-iterations", type=int, default=None)
    ap.add_argument("--frames", default=None)
    ap.add_argument("--map-case", type=int, default=1, help="1: also the truth outside the parametric family")
    ap.add_argument("--map-only", action="store_true", help="the map case alone, into calibrate-map.md/json")
    ap.add_argument("--register-case", type=int, default=1, help="1: also a camera off the SLM's grid")
    ap.add_argument(
        "--register-only", action="store_true", help="the registration case alone, into calibrate-register.md/json"
    )
    a = ap.parse_args()
    size = a.size or ("68x120" if a.quick else "270x480")
    rows, cols = (int(v) for v in size.split("x"))
    iterations = a.iterations or (200 if a.quick else 300)
    opt_iterations = a.opt_iterations or (60 if a.quick else 150)
    frames = [int(k) for k in (a.frames or ("1" if a.quick else "1,8")).split(",")]
    counts = [int(k) for k in a.counts.split(",")]
    build, cli = bl.build_and_cli(a.cli)
    out, raw = bl.results_dirs(a.out, build, "calibrate")
    out, raw = str(out), str(raw)
    env_note = "HOLOCL_PERCEPTUAL=0"
    os.environ["HOLOCL_PERCEPTUAL"] = "0"
    return a, types.SimpleNamespace(
        cli=cli,
        out=out,
        raw=raw,
        rows=rows,
        cols=cols,
        size=size,
        counts=counts,
        iterations=iterations,
        opt_iterations=opt_iterations,
        frames=frames,
        env_note=env_note,
    )


def run_trial(a, c, t):
    """One trial: a hidden display drawn (seed t + 1), captured, calibrated and scored."""
    cli, raw, counts, iterations = c.cli, c.raw, c.counts, c.iterations
    d = os.path.join(raw, f"trial{t}")
    os.makedirs(d, exist_ok=True)
    truth = draw_truth(t + 1, c.rows, c.cols)
    nominal = {"slm": truth["slm"]}
    paths = {name: os.path.join(d, name + ".json") for name in ("truth", "nominal")}
    json.dump(truth, open(paths["truth"], "w"), indent=1)
    json.dump(nominal, open(paths["nominal"], "w"), indent=1)
    if a.map_only:
        mc = map_case(cli, os.path.join(d, "map_case"), truth, paths["nominal"], iterations, a.photons, t + 1)
        return {"trial": t, "map_case": mc}
    registered = None
    if a.register_case or a.register_only:
        registered = register_case(
            cli, os.path.join(d, "register_case"), truth, paths["nominal"], iterations, a.photons, t + 1, max(counts)
        )
    if a.register_only:
        return {"trial": t, "register_case": registered}
    cal = os.path.join(d, "cal")
    run(
        [cli, "probes", "--optics", paths["nominal"], "--count", str(max(counts)), "--out", cal],
        os.path.join(d, "probes.log"),
    )
    capture_s = run(
        [
            cli,
            "capture",
            "--optics",
            paths["truth"],
            "--manifest",
            os.path.join(cal, "captures.json"),
            "--photons",
            str(a.photons),
        ],
        os.path.join(d, "capture.log"),
    )
    timing, fitted_path = calibrate_counts(cli, d, cal, paths["nominal"], counts, iterations)
    floor_dir = os.path.join(d, "floor")
    os.makedirs(floor_dir, exist_ok=True)
    manifest = os.path.join(cal, f"captures_{counts[-1]}.json")
    cmd = [cli, "calibrate", "--manifest", manifest, "--optics", paths["truth"], "--fit", "none", "--out"]
    run(cmd + [os.path.join(floor_dir, "fitted.json")], os.path.join(floor_dir, "calibrate.log"))
    floor = json.load(open(os.path.join(floor_dir, "calibration.json")))
    fitted = json.load(open(fitted_path))
    quality = display_quality(cli, d, paths, fitted_path, c.frames, c.opt_iterations)
    mapped = None
    if a.map_case:
        mapped = map_case(cli, os.path.join(d, "map_case"), truth, paths["nominal"], iterations, a.photons, t + 1)
    return {
        "trial": t,
        "map_case": mapped,
        "register_case": registered,
        "truth": truth["display"],
        "fitted": fitted["display"],
        "recovery": recovery(fitted["display"], truth["display"]),
        "capture_seconds": capture_s,
        "timing": timing,
        "heldout_truth_db": [ch["heldout_psnr_fitted_db"] for ch in floor["channels"]],
        "quality": quality,
    }


def write_report(a, c, trials):
    """calibrate.md and calibrate.json (calibrate-map.* with --map-only, calibrate-register.* with --register-only)
    in the results folder."""
    out, size, iterations, opt_iterations, env_note = c.out, c.size, c.iterations, c.opt_iterations, c.env_note
    for only, name, what, table in (
        (a.map_only, "calibrate-map", "--map-only", map_table),
        (a.register_only, "calibrate-register", "--register-only", register_table),
    ):
        if not only:
            continue
        doc = {"size": size, "photons": a.photons, "iterations": iterations, "trials": trials}
        json.dump(doc, open(os.path.join(out, name + ".json"), "w"), indent=1)
        lines = [
            f"# bench/calibrate.py {what} ({size}, RGB, {a.photons:g} photons per pixel, {iterations} iterations "
            "per colour and stage)",
        ] + table(trials)
        open(os.path.join(out, name + ".md"), "w").write("\n".join(lines) + "\n")
        print("\n".join(lines))
        return
    result = {
        "size": size,
        "photons": a.photons,
        "iterations": iterations,
        "opt_iterations": opt_iterations,
        "env": env_note,
        "trials": trials,
    }
    json.dump(result, open(os.path.join(out, "calibrate.json"), "w"), indent=1)
    lines = [
        f"# bench/calibrate.py {'--quick ' if a.quick else ''}({size}, RGB, {a.photons:g} photons per pixel, "
        f"{iterations} iterations per colour)",
        "",
        "Recovery (largest error per colour, from the largest capture count):",
        "",
        "| trial | colour | Zernike 2–15 (waves) | zero order | pupil offset (mm) | waist (rel.) |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for tr in trials:
        for c, r in enumerate(tr["recovery"]):
            lines.append(
                f"| {tr['trial']} | {'RGB'[c]} | {r['zernike_waves']:.1e} | {r['zero_order']:.1e} | "
                f"{r['offset_mm']:.1e} | {100 * r['waist_rel']:.3f} % |"
            )
    lines += [
        "",
        "Held-out prediction PSNR (dB, R / G / B) and calibration cost:",
        "",
        "| trial | captures | nominal | fitted | truth (noise floor) | seconds | peak RSS (MiB) |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for tr in trials:
        for tm in tr["timing"]:
            fmt = " / ".join
            lines.append(
                f"| {tr['trial']} | {tm['captures']} | {fmt(f'{v:.2f}' for v in tm['heldout_nominal_db'])} | "
                f"{fmt(f'{v:.2f}' for v in tm['heldout_fitted_db'])} | "
                f"{fmt(f'{v:.2f}' for v in tr['heldout_truth_db'])} | {tm['seconds']:.1f} | "
                f"{tm['peak_rss_mib']:.0f} |"
            )
    lines += [
        "",
        f"Display quality through the truth (`layers`, {opt_iterations} iterations, random-family psnr_ls in dB):",
        "",
        "| trial | K | optimized for nominal | for fitted | for truth |",
        "| --- | --- | --- | --- | --- |",
    ]
    for tr in trials:
        for q in tr["quality"]:
            lines.append(
                f"| {tr['trial']} | {q['frames']} | {q['nominal']:.2f} | {q['fitted']:.2f} | {q['truth']:.2f} |"
            )
    lines += map_table(trials) + register_table(trials)
    open(os.path.join(out, "calibrate.md"), "w").write("\n".join(lines) + "\n")
    print("\n".join(lines))


def main():
    a, c = configure()
    trials = [run_trial(a, c, t) for t in range(a.trials)]
    write_report(a, c, trials)


if __name__ == "__main__":
    main()
