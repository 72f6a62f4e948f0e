"""Field-model report: learning curves from a run's metrics.jsonl and M^ against M* for one
validation grasp per hand (keypoints coloured by min_j M_ij), from a release.

    python experiments/field_report.py --release mango_jax/data/field_model.msgpack \
        --metrics experiments/results/field_model/metrics.jsonl --out experiments/results/field_model
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from mango_jax import fields, handmodel
from mango_jax.eval.figures import plot_field
from mango_jax.train import field as T


def curves(metrics: Path, out: Path) -> Path:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    rows = [json.loads(line) for line in open(metrics)]
    tr = [(r["epoch"], r["l_reg"]) for r in rows if "l_reg" in r and "epoch" in r]
    va = [(r["step"], r["val"]["all"]) for r in rows if "val" in r]
    per_epoch = tr[-1][0] / max(rows[-1]["step"], 1) if tr else 0
    fig, ax = plt.subplots(1, 2, figsize=(10, 4))
    ax[0].plot(*zip(*tr), lw=0.8, label="train L_reg (posterior z)")
    if va:
        ax[0].plot([s * per_epoch for s, _ in va], [v["l_reg"] for _, v in va], "o-", label="val L_reg (posterior z)")
        ax[0].plot([s * per_epoch for s, _ in va], [v["l_reg_prior"] for _, v in va], "s-", label="val L_reg (prior z)")
        ax[1].plot([s * per_epoch for s, _ in va], [v["kl"] for _, v in va], "o-", label="val KL")
    ax[0].set_xlabel("epoch"); ax[0].set_ylabel("L_reg"); ax[0].legend(); ax[0].set_yscale("log")
    ax[1].set_xlabel("epoch"); ax[1].set_ylabel("KL"); ax[1].legend()
    fig.tight_layout()
    path = out / "curves.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--release", default=str(T.RELEASE))
    ap.add_argument("--metrics", default=None)
    ap.add_argument("--out", default="experiments/results/field_model")
    a = ap.parse_args()
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    if a.metrics:
        print(curves(Path(a.metrics), out))
    fm = T.load_release(a.release)
    data = T.load_data(fm.cfg)
    record = {}
    for h, (hm, g) in enumerate(zip(data.hands, data.grasps)):
        row = int(g.val[0])
        prims = jax.tree_util.tree_map(lambda x: x[g.obj[row]], data.prims)
        q0 = handmodel.initial_q(jax.random.key(row), hm, prims, fm.cfg.data.init)
        p_star = jnp.asarray(g.p_star[row])
        m_star = fields.field(p_star, prims, fm.cfg.fields)
        m_hat = T.predict_field(fm, hm, prims, q0, jnp.zeros(fm.cfg.net.dz), p_star=p_star)
        err = float(jnp.mean(jnp.abs(jnp.log1p(m_hat) - jnp.log1p(m_star))))
        path = plot_field(np.asarray(p_star), np.asarray(m_star), np.asarray(m_hat),
                          np.asarray(prims.mu), out / f"field_{hm.name}.png",
                          title=f"{hm.name} on {data.objects[g.obj[row]]} (validation grasp {row}); "
                                f"mean |log1p M^ - log1p M*| = {err:.3f}")
        record[hm.name] = dict(row=row, object=data.objects[g.obj[row]], log_l1=err, figure=str(path))
        print(path, err)
    (out / "figures.json").write_text(json.dumps(record, indent=1) + "\n")


if __name__ == "__main__":
    main()
