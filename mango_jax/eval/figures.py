"""Figures people would rather look at than read (matplotlib, headless)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from mango_jax.assets.fileio import atomic_path


def save_figure(fig, path: str | Path, dpi: int = 110) -> Path:
    """Write a matplotlib figure to ``path`` atomically (a reader never sees half a PNG) and close it."""
    import matplotlib.pyplot as plt
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=dpi)
    plt.close(fig)
    return Path(path)


def plot_field(points: np.ndarray, m_star: np.ndarray, m_hat: np.ndarray, mu: np.ndarray,
               path: str | Path, title: str = "", vmax: float = 10.0) -> Path:
    """Keypoints [N, 3] at the grasp coloured by min_j M_ij: target M* [N, G] beside prediction
    M^ [N, G], over the primitive centres mu [G, 3] (grey). Writes a PNG and returns its path."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(11, 5))
    lo, hi = np.minimum(points.min(0), mu.min(0)), np.maximum(points.max(0), mu.max(0))
    c, r = 0.5 * (lo + hi), 0.5 * float(np.max(hi - lo))
    for k, (m, name) in enumerate(((m_star, "target M*"), (m_hat, "predicted M^"))):
        ax = fig.add_subplot(1, 2, k + 1, projection="3d")
        ax.scatter(*mu.T, s=4, c="0.75", depthshade=False)
        sc = ax.scatter(*points.T, s=10, c=np.minimum(m.min(1), vmax), cmap="viridis_r", vmin=0,
                        vmax=vmax, depthshade=False)
        ax.set_title(f"{name}: min_j M_ij per keypoint")
        for set_lim, ci in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), c):
            set_lim(ci - r, ci + r)
        ax.set_box_aspect((1, 1, 1))
        ax.set_axis_off()
    fig.colorbar(sc, ax=fig.axes, shrink=0.6, label=f"min_j M_ij (sigma units, clipped at {vmax:g})")
    if title:
        fig.suptitle(title)
    return save_figure(fig, path)


def plot_table1(res: dict, splits, hands, unseen, path: str | Path, baseline: dict | None = None,
                paper: tuple[str, dict] | None = None, title: str = "") -> dict:
    """Table I as bars, one panel per split: for each hand and judge the success (mean over seeds,
    +- std as an error bar) with its robust part inside it, the optimisation baseline beside, and
    the paper's seen-hand average and zero-shot figure as dashed lines.

    res: :func:`mango_jax.eval.table1.table`'s dict; baseline: {(hand, split): {mean, std}};
    paper: (name, {split: (seen_avg, zero_shot)}). Returns {(split, hand, series): height} of
    every bar drawn (series: the judge, "<judge>, robust" or "baseline"), so a caller can check the
    picture against the table."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from mango_jax.eval.table1 import seeds_note

    backends = sorted({b for (_, _, b) in res})
    series = backends + (["baseline"] if baseline else [])
    width = 0.8 / max(len(series), 1)
    fig, axes = plt.subplots(1, len(splits), figsize=(1.6 + 1.9 * len(hands) * len(splits), 4.6),
                             sharey=True, squeeze=False)
    drawn: dict = {}
    colours = {"c": "tab:blue", "mjx": "tab:orange", "baseline": "0.6"}
    for ax, split in zip(axes[0], splits):
        x = np.arange(len(hands))
        for k, name in enumerate(series):
            off = x + (k - (len(series) - 1) / 2) * width
            labelled = set()        # each series named once, on its first bar
            for i, hand in enumerate(hands):
                r = (baseline or {}).get((hand, split)) if name == "baseline" else res.get((hand, split, name))
                if r is None:
                    continue
                # a judge that covers only some seeds says which (its bars are not the title's seeds)
                part = seeds_note(r["seeds"]) if "seeds" in r else ""
                label = "optimisation baseline" if name == "baseline" else f"mango-jax, {name}{part}"
                ax.bar(off[i], r["mean"], width, yerr=r["std"], capsize=2, color=colours.get(name, "tab:green"),
                       alpha=0.45 if name != "baseline" else 0.8, label=None if name in labelled else label)
                labelled.add(name)
                drawn[(split, hand, name)] = r["mean"]
                if "robust_mean" in r:
                    ax.bar(off[i], r["robust_mean"], width, color=colours.get(name, "tab:green"),
                           label=None if f"{name}, robust" in labelled else f"mango-jax, {name}, robust")
                    labelled.add(f"{name}, robust")
                    drawn[(split, hand, f"{name}, robust")] = r["robust_mean"]
        if paper and split in paper[1]:
            seen_avg, zero_shot = paper[1][split]
            seen_x = [i for i, h in enumerate(hands) if h not in unseen]
            if seen_x:
                ax.hlines(seen_avg, min(seen_x) - 0.45, max(seen_x) + 0.45, colors="k", linestyles="--",
                          label=f"{paper[0]}: seen avg / zero-shot")
            for i, h in enumerate(hands):
                if h in unseen:
                    ax.hlines(zero_shot, i - 0.45, i + 0.45, colors="k", linestyles="--")
        ax.set_xticks(x, [f"{h}\n(zero-shot)" if h in unseen else h for h in hands])
        ax.set_title(split)
        ax.set_ylim(0, 100)
        ax.grid(axis="y", alpha=0.3)
    axes[0][0].set_ylabel("success (%)")
    legend = {}                 # label -> handle over every panel (a series may miss a split)
    for ax in axes[0]:
        for h, lab in zip(*ax.get_legend_handles_labels()):
            legend.setdefault(lab, h)
    handles, labels = list(legend.values()), list(legend)
    fig.legend(handles, labels, loc="lower center", ncol=len(labels), fontsize=8, frameon=False)
    if title:
        fig.suptitle(title)
    fig.tight_layout(rect=(0, 0.07, 1, 1))
    save_figure(fig, path)
    return drawn
