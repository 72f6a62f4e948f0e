"""Does the field model beat fields that need no network? On a run's validation grasps (the same
q0 and key draws as training's validation), L_reg and the contact-pair error of

* ``q0 field``: M(P_e(q0)), the field of the pre-grasp keypoints (what the hand has before moving);
* ``constant``: one value for every pair, the contact-weighted median of log1p M* over training
  grasps (the L1-optimal constant);
* the release, posterior z and prior z (``train.field.evaluate``, as the run logged it).

    python experiments/field_baselines.py --config experiments/results/field_v2/config.json \\
        --release mango_jax/data/field_model.msgpack --out experiments/results/field_v2/baselines.json
"""
from __future__ import annotations

import argparse
import dataclasses
import json
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from mango_jax import fields
from mango_jax.assets.fileio import atomic_write
from mango_jax.train import field as T
from mango_jax.train import pretrain


def _weighted_median(x: np.ndarray, w: np.ndarray) -> float:
    o = np.argsort(x)
    c = np.cumsum(w[o])
    return float(x[o][np.searchsorted(c, 0.5 * c[-1])])


def constant_value(data: T.FieldData, cfg: T.FieldTrainConfig, n_rows: int = 96) -> float:
    """Contact-weighted median of log1p M* over n_rows training grasps per hand."""
    xs, ws = [], []
    for h, g in enumerate(data.grasps):
        rows = jnp.asarray(np.asarray(g.train)[:: max(len(g.train) // n_rows, 1)][:n_rows])
        b = T.batch_for(data, h, rows, jax.random.key(0), cfg)
        m = jax.vmap(lambda p, pr: fields.field(p, pr, cfg.fields))(b.p_star, b.prims)   # [B, N, G]
        xs.append(np.log1p(np.asarray(m)).ravel())
        ws.append(np.broadcast_to(np.asarray(b.weights)[..., None], m.shape).ravel())
    return _weighted_median(np.concatenate(xs), np.concatenate(ws))


def baselines(data: T.FieldData, cfg: T.FieldTrainConfig, const: float) -> dict:
    """Per hand and overall: L_reg and contact-pair error of the q0 field and the constant, on the
    run's own validation batches (``T.val_batches``: the same q0 draws as its validation)."""
    accs = [{} for _ in data.grasps]
    field = jax.vmap(lambda p, pr: fields.field(p, pr, cfg.fields))
    for h, bt, _, mask in T.val_batches(data, cfg):
        acc = accs[h]
        m_star, m_q0 = np.asarray(field(bt.p_star, bt.prims)), np.asarray(field(bt.p0, bt.prims))
        w = np.asarray(bt.weights)
        cm = (m_star < 1.0) & mask[:, None, None]
        for name, pred in (("q0_field", m_q0), ("constant", np.full_like(m_star, np.expm1(const)))):
            reg = np.asarray(jax.vmap(fields.log_l1)(pred, m_star, w))
            acc[f"{name}_l_reg"] = acc.get(f"{name}_l_reg", 0.0) + float((reg * mask).sum())
            acc[f"{name}_contact_abs"] = acc.get(f"{name}_contact_abs", 0.0) + float((np.abs(pred - m_star) * cm).sum())
        acc["n"] = acc.get("n", 0.0) + float(mask.sum())
        acc["contact_n"] = acc.get("contact_n", 0.0) + float(cm.sum())
    out = {g.hand: a for g, a in zip(data.grasps, accs)}
    out["all"] = {k: sum(a.get(k, 0.0) for a in accs) for k in accs[0]}
    return {h: {f"{p}_{m}": a[f"{p}_l_reg"] / a["n"] if m == "l_reg" else a[f"{p}_contact_abs"] / max(a["contact_n"], 1)
                for p in ("q0_field", "constant") for m in ("l_reg", "contact_err")} | {"grasps": int(a["n"])}
            for h, a in out.items()}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--config", type=Path, required=True, help="the run's config.json")
    ap.add_argument("--release", type=Path, default=None, help="a release of that run (adds its rows)")
    ap.add_argument("--encoder", type=Path, default=None, help="the encoder the run used, where it is not the package's")
    ap.add_argument("--out", type=Path, required=True)
    a = ap.parse_args(argv)
    cfg = T.saved_config(json.loads(a.config.read_text()))
    data = T.load_data(cfg)
    if a.encoder:
        enc_cfg, enc_params = pretrain.load_release(a.encoder)
        data = dataclasses.replace(data, enc_cfg=enc_cfg.encoder, enc_params=enc_params["encoder"])
    const = constant_value(data, cfg)
    res = {"constant_log1p": const, "baselines": baselines(data, cfg, const)}
    if a.release:
        fm = T.load_release(a.release, a.encoder)
        res["release"] = {"file": str(a.release), "step": fm.meta["step"],
                          "val": T.evaluate(fm.params, data, fm.cfg)}
    atomic_write(a.out, json.dumps(res, indent=1))
    for h, r in res["baselines"].items():
        rel = res.get("release", {}).get("val", {}).get(h, {})
        print(f"{h}: q0 field L_reg {r['q0_field_l_reg']:.4f} contact {r['q0_field_contact_err']:.2f} | "
              f"constant {r['constant_l_reg']:.4f} contact {r['constant_contact_err']:.2f}"
              + (f" | release {rel['l_reg']:.4f} (prior {rel['l_reg_prior']:.4f}) contact {rel['contact_err']:.2f}" if rel else ""))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
