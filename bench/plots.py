"""Plots of the benches whose programs do not draw their own (C++ benches have no matplotlib):
accuracy.png from accuracy.json — error of one loss_and_gradient against its median time, log-log.
Called by bench/report.py; alone: python3 bench/plots.py <results folder>."""
import json
import os
import sys


def accuracy_plot(folder):
    path = os.path.join(folder, "accuracy.json")
    if not os.path.exists(path):
        return None
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    rows = [r for r in json.load(open(path))["rows"] if "median_ms" in r and not r.get("reference")]
    fig, ax = plt.subplots(figsize=(7.5, 4.8))
    marker = {"clfft": "s", "vkfft": "o", "fftw": "^"}
    for r in rows:
        color = ("tab:blue" if r["precision"] == "float" else "tab:red")
        face = color if r["pruning"] else "none"
        err = max(r["grad_rel_l2"], 1e-17)  # a bit-identical variant would vanish from a log axis
        ax.scatter(r["median_ms"], err, marker=marker.get(r["backend"], "x"), edgecolors=color, facecolors=face,
                   s=60 if r["vector_width"] > 1 else 28, zorder=3)
    front = sorted((r for r in rows if r.get("pareto")), key=lambda r: r["median_ms"])
    if front:
        ax.step([r["median_ms"] for r in front], [max(r["grad_rel_l2"], 1e-17) for r in front], where="post",
                color="grey", lw=0.8, zorder=2, label="Pareto front")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("one loss_and_gradient, median ms")
    ax.set_ylabel("∂L/∂φ relative L2 vs double reference")
    from matplotlib.lines import Line2D
    legend = [Line2D([], [], ls="", marker=m, color="k", mfc="none", label=b) for b, m in marker.items()]
    legend += [Line2D([], [], ls="", marker="o", color=c, label=p) for p, c in (("float", "tab:blue"),
                                                                               ("double", "tab:red"))]
    legend += [Line2D([], [], ls="", marker="o", color="k", mfc="k", label="pruning on (filled)"),
               Line2D([], [], ls="", marker="o", color="k", mfc="none", ms=9, label="vector width > 1 (large)")]
    if front:
        legend.append(Line2D([], [], color="grey", lw=0.8, label="Pareto front"))
    ax.legend(handles=legend, fontsize=7, loc="best")
    r0 = rows[0] if rows else {}
    ax.set_title(f"error against time, {r0.get('rows')}×{r0.get('cols')}×{r0.get('channels')}, B = {r0.get('pupils')}")
    ax.grid(alpha=0.3, which="both")
    fig.tight_layout()
    out = os.path.join(folder, "accuracy.png")
    fig.savefig(out + ".tmp.png", dpi=110)
    os.replace(out + ".tmp.png", out)
    plt.close(fig)
    return out


if __name__ == "__main__":
    print(accuracy_plot(sys.argv[1]))
