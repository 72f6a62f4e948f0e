"""Typed configs for Gaussian fitting; paper values (Sec. III-C) are the defaults.

``default_config()`` is the full-resolution (GPU) setting; ``cpu_config()`` is a small setting for
2-core CPUs (it is what produced the committed files). Override fields by dotted key with
``override(cfg, {"render.size": 96, "refine.tau_f": 0.004})`` (the project's one config system,
:mod:`mango_jax.config`; on the CLI ``--config.render.size=96``). Configs are frozen and hashable,
so they can be static arguments of ``jax.jit``.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

from mango_jax.config import apply_overrides


@dataclass(frozen=True)
class RenderConfig:
    size: int = 256            # H = W, pixels
    n_views: int = 48          # C views on a Fibonacci sphere
    fov_deg: float = 40.0
    tile: int = 16             # tile side (pixels); must divide size
    tile_k: int = 256          # Gaussians composited per tile (nearest first)
    views_per_step: int = 4    # views rendered per optimisation step


@dataclass(frozen=True)
class LossConfig:
    lambda_c: float = 0.8      # weighted L1 (paper)
    lambda_s: float = 0.2      # D-SSIM (paper)
    ssim_window: int = 11


@dataclass(frozen=True)
class DensifyConfig:
    """Stage 1: geometry-driven densification (3DGS adaptive density control, fixed capacity).

    init_flat: the initial Gaussians are tangent discs (normal axis = the sample's normal, scaled by
    init_flat) rather than 3DGS's isotropic balls. Why: a split draws its children from the parent's
    Gaussian, so isotropic parents put children millimetres off the surface (on a 6 cm cube, 429 of
    512 were > 0.9 mm off a face after the first split round; 228 with discs). 0.1 is a measured choice
    (experiments/results/gaussians.md: 0.2-0.3 keep plates thicker but lose the edge concentration).
    grad_threshold: 2e-4 is the 3DGS value for ~1000 px images. At 32-64 px every Gaussian's
    gradient is above it, so the first round splits all of them and fills the capacity uniformly;
    cpu_config() uses 3e-3, which on a cube splits edge Gaussians (median 4.7e-3) before mid-face
    ones (2.0e-3). The full-resolution default keeps 2e-4 (not measured at 256 px).
    """
    iters: int = 1500
    capacity: int = 4096       # fixed number of slots; inactive slots are masked
    init_points: int = 512     # initial Gaussians, area-uniform samples of the mesh
    init_opacity: float = 0.5
    init_flat: float = 0.1     # normal-axis / in-plane initial scale (1 = isotropic, as in 3DGS)
    densify_from: int = 100
    densify_until: int = 1200
    densify_every: int = 100
    grad_threshold: float = 2e-4   # mean image-space positional gradient, NDC units (3DGS value)
    percent_dense: float = 0.01    # clone if max scale <= this * bounding radius, else split
    prune_opacity: float = 0.005   # 3DGS opacity pruning threshold
    prune_scale: float = 0.5       # prune Gaussians larger than this * bounding radius
    lambda_opa: float = 0.02       # opacity sparsity (paper)
    opa_warmup: int = 300          # L_opa is switched on after this many steps (paper: "short warm-up")
    lr_means: float = 1.6e-3       # times bounding radius (m); 10x the 3DGS value for short runs
    lr_scales: float = 5e-3        # log scale
    lr_quats: float = 1e-3
    lr_opacity: float = 5e-2       # logit
    lr_color: float = 5e-3         # logit


@dataclass(frozen=True)
class SelectConfig:
    """Stage 2: fixed-budget selection, score = o * A * (1 + beta * H).

    suppress: candidates are taken in score order, but one whose centre lies within ``suppress``
    sigma of an already kept primitive is skipped (refilled later at suppress/2, /4, 0). Why: the
    paper relies on L_opa to make overlapping flat-region splats transparent before selection; at
    our short budgets it does not (mid-face opacity median 0.68 on a cube), so plain top-G by o * A
    keeps the large overlapping mid-face plates and drops the small edge ones (edge share 0.23 ->
    0.02-0.04). 0 gives the paper's plain top-G.
    """
    budget: int = 256          # G (paper)
    beta: float = 0.2          # curvature boost cap (paper)
    suppress: float = 2.0      # skip candidates within this many sigma of a kept one (0 = plain top-G)


@dataclass(frozen=True)
class RefineConfig:
    """Stage 3: surface-alignment refinement (densification off; mu, R, sigma only).

    tau_l, tau_h band the plate thickness s1 (std dev, metres): 0.1-0.5 mm keeps plates thin against
    objects of 4-40 cm (s1/s3 <= 1/6 at the tau_f floor) while staying far above float32 noise.
    tau_f = 3 mm floors the two in-plane axes: G = 256 plates over a 10 cm object's ~0.03 m^2 leave
    ~6 mm radius each, so 3 mm is a floor that still lets plates on small or sharp features stay small.
    """
    iters: int = 500
    n_samples: int = 8192      # mesh surface samples for x_j, n^m_j (nearest by brute force)
    lambda_surf: float = 1e4   # per m^2
    lambda_norm: float = 1e-1
    lambda_plate: float = 1e4  # per m: must dominate the photo term's pull towards thick splats
    tau_l: float = 1e-4        # m
    tau_h: float = 5e-4        # m
    tau_f: float = 3e-3        # m
    lr_means: float = 1e-3     # times bounding radius (m)
    lr_scales: float = 3e-2
    lr_quats: float = 5e-3


@dataclass(frozen=True)
class FitConfig:
    render: RenderConfig = field(default_factory=RenderConfig)
    loss: LossConfig = field(default_factory=LossConfig)
    densify: DensifyConfig = field(default_factory=DensifyConfig)
    select: SelectConfig = field(default_factory=SelectConfig)
    refine: RefineConfig = field(default_factory=RefineConfig)
    seed: int = 0


def default_config() -> FitConfig:
    """Full-resolution setting (GPU)."""
    return FitConfig()


def cpu_config() -> FitConfig:
    """Small setting for a 2-core CPU: 64 x 64 images, 16 views, 400 + 150 steps."""
    return override(FitConfig(), {
        "render.size": 64, "render.n_views": 16, "render.tile": 8, "render.tile_k": 64,
        "render.views_per_step": 1,
        "densify.iters": 300, "densify.capacity": 1024, "densify.init_points": 384,
        "densify.densify_from": 40, "densify.densify_until": 240, "densify.densify_every": 25,
        "densify.opa_warmup": 100, "densify.grad_threshold": 3e-3,
        "refine.iters": 120, "refine.n_samples": 4096, "refine.lr_means": 2e-3,
        "refine.lr_quats": 2e-2,  # 5e-3 leaves edge plates tilted ~23 deg after 120 steps
    })


# The test budget on top of cpu_config(): about a minute per object on 2 cores (the test suite's
# and experiments/gaussians_edge_probe.py's setting, not a fitting quality).
TINY = {
    "render.size": 32, "render.n_views": 10, "render.tile": 8, "render.tile_k": 64,
    "densify.iters": 150, "densify.capacity": 512, "densify.init_points": 256,
    "densify.densify_from": 20, "densify.densify_until": 120, "densify.densify_every": 20,
    "densify.opa_warmup": 50, "refine.iters": 100, "refine.n_samples": 2048,
}


def tiny_config() -> FitConfig:
    """cpu_config() with the :data:`TINY` test budget."""
    return override(cpu_config(), TINY)


def override(cfg, updates: dict):
    """Return ``cfg`` with dotted-key ``updates`` applied (typed values, or strings parsed by the
    field's type); an unknown key raises ValueError listing the valid ones (mango_jax.config);
    the result is validated."""
    return validate(apply_overrides(cfg, updates))


def validate(cfg: FitConfig) -> FitConfig:
    """Raise ValueError on a config that cannot fit (checked before anything is written)."""
    from mango_jax.config import validate_positive
    validate_positive(cfg, ("render.size", "render.n_views", "render.tile", "render.tile_k",
                            "render.views_per_step", "render.fov_deg", "densify.iters",
                            "densify.capacity", "densify.init_points", "select.budget",
                            "refine.iters", "refine.n_samples"))
    if cfg.render.size % cfg.render.tile:
        raise ValueError(f"config render.tile={cfg.render.tile} must divide render.size="
                         f"{cfg.render.size}")
    return cfg


def to_dict(cfg) -> dict:
    return dataclasses.asdict(cfg)
