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

from mango_jax import fields
from mango_jax.hands import handmodel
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


def run_record(metrics: Path, path: Path, device: str, command: str, params: int | None) -> Path:
    """Record of a training run: final validation metrics per hand, speed, epochs."""
    from mango_jax.eval import records
    rows_in = [json.loads(line) for line in open(metrics)]
    val = [r for r in rows_in if "val" in r]
    sps = [r["steps_per_s"] for r in rows_in if "steps_per_s" in r]
    last = rows_in[-1]
    epochs = last.get("epoch", 0.0)
    rows = [[h, round(v["l_reg"], 4), round(v["l_reg_prior"], 4), round(v["kl"], 2),
             round(v["contact_err"], 3), int(v["contact_pairs"]), v["grasps"]]
            for h, v in (val[-1]["val"].items() if val else [])]
    speed = float(np.median(sps)) if sps else float("nan")
    note = (f"step {last['step']}, {epochs:.2f} epochs, {speed:.1f} steps/s (median of log windows), "
            f"params {params}")
    return records.write_record(path, command=command, device=device, note=note,
                                columns=["hand", "val L_reg (posterior z)", "val L_reg (prior z)",
                                         "val KL", "contact-pair error mean abs(M^ - M*) over M* < 1",
                                         "contact pairs", "val grasps"],
                                rows=rows, numbers=dict(steps_per_s=speed, epochs=epochs,
                                                        step=last["step"], val=val[-1]["val"] if val else {}))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--release", default=str(T.RELEASE))
    ap.add_argument("--encoder", default=None, help="the encoder the release was trained with, where it is "
                    "not the package's (a release staged before it replaces the package's)")
    ap.add_argument("--metrics", default=None)
    ap.add_argument("--out", default="experiments/results/field_model")
    ap.add_argument("--record", default=None, help="write a run record (needs --metrics)")
    ap.add_argument("--device", default="unknown", help="card the run trained on, for the record")
    ap.add_argument("--command", default="python -m mango_jax train", help="training command, for the record")
    a = ap.parse_args()
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    if a.metrics:
        print(curves(Path(a.metrics), out))
    fm = T.load_release(a.release, a.encoder)
    if a.record and a.metrics:
        n_par = sum(int(np.size(x)) for x in jax.tree_util.tree_leaves(fm.params))
        print(run_record(Path(a.metrics), Path(a.record), a.device, a.command, n_par))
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
