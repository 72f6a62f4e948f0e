"""Figures people would rather look at than read (matplotlib, headless)."""
from __future__ import annotations

from pathlib import Path

import numpy as np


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
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
