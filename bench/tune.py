#!/usr/bin/env python3
"""Derives the tuning table's per-device rows (lib/src/device/tuning_table.inc) from bench results.

CLBlast's idea: the benches measure, this script turns their results into table rows, the library reads the table.
For every bench/results/<device>/ it reads
  accuracy.json  whole loss_and_gradient at vector width 1 and the tuned width (float, pruning off): `vec` is the
                 faster width, summed over the FFT backends measured at both;
  pruning.json   per-pupil speed-up of the pruned path against the small grid's share of the pixels:
                 `prune_max_fraction` is the largest pruned share still faster, raised to the next 0.05 but kept
                 below the first share measured slower (or the run's own --max-fraction when no pruned share was
                 slower: run `bench_pruning --max-fraction 0.5` to measure above it).
Parameters no bench sweeps (refocus_*, band_run, partial_stride) keep their hand rows.

  bench/tune.py            print the rows and where each value comes from
  bench/tune.py --write    rewrite the generated block of tuning_table.inc (then rebuild)
  bench/tune.py --check    exit 1 when the committed block differs from what the results give
"""
import argparse
import json
import math
import pathlib
import sys

ROOT = pathlib.Path(__file__).resolve().parent.parent
TABLE = ROOT / "lib" / "src" / "device" / "tuning_table.inc"
BEGIN, END = "// BEGIN bench/tune.py", "// END bench/tune.py"


def load(path):
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None


def vec_row(acc):
    """(value, why) from accuracy.json, or None when it did not time two widths of one backend."""
    times = {}
    for r in acc.get("rows", []):
        if r.get("precision") == "float" and not r.get("pruning") and r.get("median_ms"):
            times.setdefault(r["backend"], {})[int(r["vector_width"])] = float(r["median_ms"])
    both = {b: t for b, t in times.items() if len(t) >= 2}
    if not both:
        return None
    widths = sorted(set.intersection(*(set(t) for t in both.values())))
    if len(widths) < 2:
        return None
    total = {w: sum(t[w] for t in both.values()) for w in widths}
    best = min(widths, key=lambda w: total[w])
    why = ", ".join(f"width {w} {total[w]:.0f} ms" for w in widths)
    return best, f"accuracy.json, float loss_and_gradient summed over {'/'.join(sorted(both))}: {why}"


def prune_row(pr):
    rows = [r for r in pr.get("rows", []) if r.get("case") == "per_pupil" and r.get("pruned")]
    if not rows:
        return None
    faster = [r["pixel_share"] for r in rows if r["speedup"] > 1]
    slower = [r["pixel_share"] for r in rows if r["speedup"] <= 1]
    if not faster:
        return 0.0, "pruning.json: no pruned pupil was faster"
    top = max(faster)
    value = math.ceil(top / 0.05 - 1e-9) * 0.05
    if slower and min(slower) > top:
        value = min(value, min(slower) - 0.01)
        why = f"faster up to share {top:.3f}, slower at {min(slower):.3f}"
    else:
        value = max(value, float(pr.get("max_fraction", value)))
        why = f"faster at every pruned share (up to {top:.3f}; the run's bar {pr.get('max_fraction')})"
    return round(min(value, 0.5), 2), "pruning.json: " + why


def generated_block(results):
    lines = [BEGIN]
    for d in sorted(p for p in results.iterdir() if p.is_dir()):
        rows = []
        name = None
        acc = load(d / "accuracy.json")
        if acc and not acc["meta"].get("quick"):
            name = acc["meta"]["device"]
            v = vec_row(acc)
            if v:
                rows.append(("vec", v))
        pr = load(d / "pruning.json")
        if pr and not pr["meta"].get("quick"):
            name = name or pr["meta"]["device"]
            v = prune_row(pr)
            if v:
                rows.append(("prune_max_fraction", v))
        if not rows:
            continue
        lines.append(f"// {d.name}")
        for param, (value, why) in rows:
            lines.append(f"// {param}: {why}")
            shown = f"{value:g}"
            lines.append(f'{{"{param}", "any", "", {json.dumps(name)}, {shown}}},')
    lines.append(END)
    return "\n".join(lines)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--write", action="store_true", help="rewrite the generated block of tuning_table.inc")
    ap.add_argument("--check", action="store_true", help="exit 1 if tuning_table.inc is stale")
    ap.add_argument("--results", type=pathlib.Path, default=ROOT / "bench" / "results")
    a = ap.parse_args()
    text = TABLE.read_text()
    if BEGIN not in text or END not in text:
        sys.exit(f"bench/tune.py: {TABLE} has no '{BEGIN}' … '{END}' block")
    head, rest = text.split(BEGIN, 1)
    _, tail = rest.split(END, 1)
    new = head + generated_block(a.results) + tail
    if a.check:
        if new != text:
            sys.exit("bench/tune.py: tuning_table.inc is stale against bench/results: run bench/tune.py --write")
        print("tuning_table.inc matches bench/results")
    elif a.write:
        tmp = TABLE.with_suffix(".inc.tmp")
        tmp.write_text(new)
        tmp.replace(TABLE)
        print(f"wrote {TABLE.relative_to(ROOT)}")
    else:
        print(generated_block(a.results))


if __name__ == "__main__":
    main()
