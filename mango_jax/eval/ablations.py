"""The ablation variants of Table II (paper Sec. IV-D, Q3-Q6) and the primitive budget G.

A :class:`Variant` is a name, a description, dotted overrides of the field trainer's config
(:class:`mango_jax.train.field.FieldTrainConfig`) and of the realisation's
(:class:`mango_jax.optim.RealiseConfig`), the primitive set it reads (kind, G) and the paper's
numbers for orientation. Every variant starts from one shared training config (same data,
schedule and seeds as the full model) and one shared evaluation config (Table I's protocol and
judge); :func:`train_config` and :func:`eval_config` apply a variant's overrides to them.
:data:`VARIANTS` is the registry, in Table II's row order.
"""
from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

from mango_jax import assets, config as config_lib
from mango_jax.dataset import field_data as fd

# Table II of the paper (Isaac Gym), split -> (seen-hand average, unseen hand): orientation only.
PAPER = {
    "full": {"cmap.test": (97.59, 84.17), "ycb_novel.test": (89.47, 81.47)},
    "nokin": {"cmap.test": (89.14, 77.53), "ycb_novel.test": (85.28, 74.50)},
    "euclidean": {"cmap.test": (82.47, 65.53), "ycb_novel.test": (76.29, 61.50)},
    "pointcloud": {"cmap.test": (71.81, 54.10), "ycb_novel.test": (66.49, 51.63)},
    "meshfit": {"cmap.test": (84.16, 74.07), "ycb_novel.test": (81.13, 67.90)},
}


@dataclasses.dataclass(frozen=True)
class Variant:
    """One row of Table II.

    train / realise: dotted overrides (key, value) of FieldTrainConfig / RealiseConfig, beyond
    the primitive set; objects: the primitive set's kind (FieldDataConfig.objects); g: its budget
    G (primitives per object); paper: split -> (seen avg, unseen) of the paper's Table II, or {}.
    """
    name: str
    description: str
    train: tuple[tuple[str, Any], ...] = ()
    realise: tuple[tuple[str, Any], ...] = ()
    objects: str = "gaussians"
    g: int = fd.DEFAULT_G
    paper: dict = dataclasses.field(default_factory=dict, hash=False, compare=False)


def _g(g: int) -> Variant:
    return Variant(f"g{g}", f"G = {g} splatting-fitted Gaussians per object (full model otherwise; "
                   f"accuracy against cost)", g=g)


def _floor(mm: int) -> Variant:
    return Variant(f"floor{mm}mm", f"full model with every Gaussian's sigma raised to at least {mm} mm "
                   f"(a thickness floor for the Mahalanobis field)", train=(("data.sigma_floor", mm / 1000),))


VARIANTS: dict[str, Variant] = {v.name: v for v in (
    Variant("full", "MANGO-Grasp: Mahalanobis fields on G = 256 splatting-fitted Gaussians, "
            "encoder with L_kin", paper=PAPER["full"]),
    Variant("nokin", "Q3: robot encoder pretrained without L_kin (morphology identity only)",
            train=(("encoder", "nokin"),), paper=PAPER["nokin"]),
    Variant("euclidean", "Q4: Euclidean fields |p_i - mu_j| (m) to the Gaussians' centres, in the "
            "loss and in L_guide / L_pen", train=(("fields", "euclidean"),),
            realise=(("field", "euclidean"), ("pen_nearest", "euclidean")), paper=PAPER["euclidean"]),
    # No covariance: the npz holds an isotropic sigma (half the mean spacing of the points), so
    # the Mahalanobis field is the Euclidean distance in units of the spacing (the paper: the
    # fields "reduce to Euclidean"); the loss keeps the full model's dynamic range.
    Variant("pointcloud", "Q5: point cloud (G farthest-point samples with normals, isotropic)",
            objects="pointcloud", paper=PAPER["pointcloud"]),
    Variant("meshfit", "Q6: mesh-fitted primitives (curvature-adaptive samples, quadric fits)",
            objects="meshfit", paper=PAPER["meshfit"]),
    _g(64), _g(128), _g(512),
    # Not the paper's: the splatting fits are plates ~0.3 mm thick, so the field along the normal
    # is steep (the 10-epoch Table II ordered the variants by primitive thickness); these keep the
    # Gaussians and raise every sigma to a floor (fields.with_sigma_floor); 8 and 12 mm bracket the
    # floor the training-object validation (experiments/val_select.py) picks for the release.
    _floor(2), _floor(5), _floor(8), _floor(12),
)}
ALIASES = {"g256": "full"}     # G = 256 is the full model


def get(name: str) -> Variant:
    """The variant called ``name`` (``g256`` is ``full``); ValueError lists the valid names."""
    name = ALIASES.get(name, name)
    if name not in VARIANTS:
        raise ValueError(f"unknown ablation variant {name!r}; valid: {', '.join(VARIANTS)} "
                         f"(or {', '.join(ALIASES)})")
    return VARIANTS[name]


def select(names: list[str] | tuple[str, ...] | str | None) -> list[Variant]:
    """Variants by name (comma-separated string or list; empty = all), registry order, no repeats."""
    if isinstance(names, str):
        names = [n for n in names.split(",") if n.strip()]
    if not names:
        return list(VARIANTS.values())
    want = {get(n.strip()).name for n in names}
    return [v for v in VARIANTS.values() if v.name in want]


def train_overrides(v: Variant) -> dict[str, Any]:
    """All dotted FieldTrainConfig overrides of ``v``, the primitive set included (the committed
    G reads as 0, so the full variant's config is the base config itself)."""
    return {**dict(v.train), "data.objects": v.objects,
            "data.primitives_g": 0 if v.g == fd.DEFAULT_G else v.g}


def train_config(v: Variant, base):
    """``base`` (FieldTrainConfig shared by every variant) with ``v``'s overrides, validated."""
    from mango_jax.train import field
    return field.validate(config_lib.apply_overrides(base, train_overrides(v)))


def eval_config(v: Variant, base, release: str | Path):
    """``base`` (EvalConfig shared by every variant: splits, hands, seeds, judges) for ``v``'s
    release, with ``v``'s realisation overrides. The guidance field is always the one the model
    was trained on (the Table I driver sets it from the release as well)."""
    from mango_jax.train.field import FieldTrainConfig
    fields_kind = dict(v.train).get("fields", FieldTrainConfig().fields)
    realise = config_lib.apply_overrides(base.realise, {**dict(v.realise), "field": fields_kind})
    realise.validate()
    return dataclasses.replace(base, release=str(release), realise=realise)


def needed_objects(train_cfg, eval_cfg) -> list[str]:
    """Objects whose primitives a run reads: the training objects and the evaluated test objects."""
    objs = list(train_cfg.train_objects) or list(assets.split_objects(fd.TRAIN_SPLIT))
    for s in eval_cfg.splits:
        objs += assets.split_objects(s)[:eval_cfg.objects_limit or None]
    return list(dict.fromkeys(objs))


def missing_primitives(v: Variant, objects: list[str], root: str | Path | None = None) -> list[str]:
    """Objects of ``objects`` that have no primitives file of ``v``'s set (kind, G) under ``root``."""
    return [o for o in objects if not fd.primitives_path(o, v.objects, root, v.g).is_file()]


def fit_command(v: Variant, objects: list[str], root: str | Path | None = None) -> str:
    """The command that fits ``v``'s missing primitive set."""
    out = f" --out {root}" if root else ""
    if v.g != fd.DEFAULT_G:
        return f"python -m mango_jax gaussians budgets --budgets {v.g}{out} " + " ".join(objects[:3]) + \
            (" ..." if len(objects) > 3 else "") + "  (or --all; GPU: experiments/device/ablation_gaussians.sh)"
    return "python -m mango_jax gaussians fit --preset cpu" + out + " " + " ".join(objects[:3])
