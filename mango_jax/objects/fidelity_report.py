"""Fidelity over many objects (host side): one record per object, decomposition and collision
mode ('hulls': the decomposition as the simulation test collides it; 'primitives': with the
opt-in primitive substitution), their summary and a markdown report."""
from __future__ import annotations

import dataclasses
import datetime
import statistics

from mango_jax.objects.decompose import DecompositionConfig, is_cached
from mango_jax.objects.fidelity import FAIL_P95_MM, FidelityConfig, object_fidelity
from mango_jax.objects.mesh import load_object
from mango_jax.objects.primitives import PrimitiveConfig

MODES = ("hulls", "primitives")


@dataclasses.dataclass(frozen=True)
class FidelityRunConfig:
    """fidelity: the metrics' sampling; primitives: the substitution's settings ('primitives'
    mode); decomposition: overrides applied to every decomposition measured."""
    fidelity: FidelityConfig = FidelityConfig()
    primitives: PrimitiveConfig = PrimitiveConfig()
    decomposition: DecompositionConfig = DecompositionConfig()


def run(names: list[str], decompositions: dict[str, DecompositionConfig],
        modes=MODES, cfg: FidelityRunConfig = FidelityRunConfig(), skip_uncached: bool = False,
        progress: bool = True) -> dict:
    """Records of every object x decomposition (label -> config) x mode. ``skip_uncached``:
    objects whose decomposition is in no cache are listed as skipped, not decomposed (CoACD
    takes minutes per object). An object whose measurement raises is listed under the run's
    'errors' with the message, and the others go on (an hour's run is not lost to one)."""
    from tqdm import tqdm

    bad = [m for m in modes if m not in MODES]
    if bad:
        raise ValueError(f"unknown fidelity modes {bad}; valid: {MODES}")
    runs = [dict(decomposition=label, decomposition_key=d.key(), mode=m, objects=[], skipped=[],
                 errors=[])
            for label, d in decompositions.items() for m in modes]
    bar = tqdm(names, desc="collision fidelity", unit="obj", disable=not progress)
    for name in bar:
        obj = load_object(name)
        for r in runs:
            d = decompositions[r["decomposition"]]
            if skip_uncached and not is_cached(obj, d):
                r["skipped"].append(name)
                continue
            prim = cfg.primitives if r["mode"] == "primitives" else None
            try:
                r["objects"].append(object_fidelity(obj, d, prim, cfg.fidelity))
            except Exception as e:  # noqa: BLE001 -- recorded, reported, and the exit status says so
                r["errors"].append(dict(name=name, error=f"{type(e).__name__}: {e}"))
    return dict(date=datetime.date.today().isoformat(),
                config=dict(fidelity=dataclasses.asdict(cfg.fidelity),
                            primitives=dataclasses.asdict(cfg.primitives),
                            decompositions={k: dict(dataclasses.asdict(v), key=v.key())
                                            for k, v in decompositions.items()}),
                runs=[dict(r, summary=summarise(r["objects"])) for r in runs])


def reason(rec: dict) -> str:
    """Why an object misses p95 <= FAIL_P95_MM, from which side holds the far samples: added
    material (inside: concavities filled by convex hulls, the hull budget) or missing material
    (outside: hull faces cutting the surface; on the objects checked, experiments/
    fidelity_vertex_bound.py, it went once the hulls could keep more than 32 vertices)."""
    s = rec["surface"]
    if s["p95"] <= FAIL_P95_MM:
        return ""
    ins, out = s["inside"]["frac_over"], s["outside"]["frac_over"]
    if ins >= 2 * out:
        return "added: concavities filled by convex hulls"
    if out >= 2 * ins:
        return "missing: hull faces cut the surface (vertex bound)"
    return "both: concavities filled, surface cut (vertex bound)"


def summarise(records: list[dict]) -> dict:
    """Counts and medians of one run's records."""
    if not records:
        return dict(n=0)
    p95 = [r["surface"]["p95"] for r in records]
    shapes = [r["n_shapes"] for r in records]
    prims = sum(sum(v for k, v in r["shapes"].items() if k != "hull") for r in records)
    wt = [r["volume"] for r in records if r["volume"].get("watertight")]
    return dict(n=len(records), pass_p95=sum(p <= FAIL_P95_MM for p in p95),
                median_p95_mm=round(statistics.median(p95), 3), max_p95_mm=round(max(p95), 3),
                median_mean_mm=round(statistics.median(r["surface"]["mean"] for r in records), 3),
                shapes=sum(shapes), primitives=prims,
                watertight=len(wt),
                median_abs_vol_diff_pct=round(statistics.median(abs(v["diff_pct"]) for v in wt), 3)
                if wt else None,
                failing=[r["name"] for r in records if r["surface"]["p95"] > FAIL_P95_MM])


def _label(r: dict) -> str:
    return f"{r['decomposition']} {r['mode']}"


_LETTER = {"hull": "h", "sphere": "s", "capsule": "c", "cylinder": "y", "box": "b"}


def _kinds(rec: dict) -> str:
    return "+".join(f"{v}{_LETTER[t]}" for t, v in sorted(rec["shapes"].items()))


def _vol(rec: dict) -> str:
    v = rec["volume"]
    if not v.get("watertight"):
        return "open"
    return f"{v['diff_pct']:+.1f} / {v['sym_diff_pct']:.1f}"


def markdown(doc: dict) -> str:
    """The report: provenance, method, a summary per run and a per-object table (mm)."""
    runs = doc["runs"]
    dc = doc["config"]["decompositions"]
    lines = [f"## Object collision fidelity ({doc['date']})", "",
             f"{doc['date']}, commit {doc.get('commit', '?')}, {doc.get('machine', '?')}: "
             f"`{doc.get('command', '?')}`.", "",
             "Distance from the mesh surface to the collision surface (the boundary of the union of "
             f"the object's collision shapes): {doc['config']['fidelity']['n_surface']} area-uniform "
             "samples of the mesh surface (seed "
             f"{doc['config']['fidelity']['seed']}), each at its exact distance (hulls: face planes "
             "and triangles; primitives: analytic; inside the union: to the union's boolean mesh). "
             "*inside*: samples within the union (collision surface outside the true one: material "
             "added); *outside*: samples outside every shape (material missing). Volume: Monte Carlo, "
             f"{doc['config']['fidelity']['n_volume']} uniform points in the bounding box, union vs "
             "mesh for watertight meshes only (signed difference / symmetric difference, % of the "
             "mesh volume). Decompositions: " + "; ".join(
                 f"{k} = {v['max_hulls']} hulls x {v['max_vertices_per_hull']} vertices, threshold "
                 f"{v['threshold']} (key {v['key']})" for k, v in dc.items())
             + ". Primitive substitution: tolerance {tolerance:g} m, types {t}, {n_samples} samples "
               "(seed {seed}).".format(t="/".join(doc["config"]["primitives"]["types"]),
                                      **doc["config"]["primitives"]), "",
             "| run | objects | p95 <= 2 mm | median p95 | max p95 | median mean | shapes | "
             "primitives | watertight median abs vol diff % |", "|" + " --- |" * 9]
    for r in runs:
        s = r["summary"]
        if not s["n"]:
            lines.append(f"| {_label(r)} | 0 (skipped {len(r['skipped'])}) |" + " |" * 7)
            continue
        lines.append(f"| {_label(r)} | {s['n']}" + (f" (skipped {len(r['skipped'])})" if r["skipped"]
                                                     else "")
                     + f" | {s['pass_p95']} | {s['median_p95_mm']:.2f} | {s['max_p95_mm']:.2f} | "
                       f"{s['median_mean_mm']:.2f} | {s['shapes']} | {s['primitives']} | "
                       f"{s['median_abs_vol_diff_pct']} |")
    for r in runs:
        lines += [f"\nError ({_label(r)}) {e['name']}: {e['error']}" for e in r["errors"]]
    by_run = [{rec["name"]: rec for rec in r["objects"]} for r in runs]
    names = list(dict.fromkeys(n for b in by_run for n in b))
    # full detail for the first run, less for the others of its decomposition, p95 for the rest
    detail = [4] + [3 if r["decomposition"] == runs[0]["decomposition"] else 2 for r in runs[1:]]
    head = ["object", "wt"]
    for r, k in zip(runs, detail):
        head += [f"{_label(r)}: shapes", "p95" if k == 2 else "mean / p95 / max"]
        head += ["inside / outside p95"] * (k == 4) + ["vol % (sym)"] * (k >= 3)
    head.append(f"why p95 > {FAIL_P95_MM:g} mm ({_label(runs[0])})")
    lines += ["", "Shapes: h hulls, s spheres, c capsules, y cylinders, b boxes. Distances in mm; "
              "inside / outside p95 over the samples on that side; vol: union vs mesh, signed and "
              "symmetric difference in % (watertight meshes).", "",
              "| " + " | ".join(head) + " |", "|" + " --- |" * len(head)]
    for n in names:
        first = next(b[n] for b in by_run if n in b)
        row = [n, "yes" if first["watertight"] else "no"]
        for b, k in zip(by_run, detail):
            rec = b.get(n)
            if rec is None:
                row += ["-"] * k
                continue
            s = rec["surface"]
            row += [_kinds(rec), f"{s['p95']:.2f}" if k == 2 else
                    f"{s['mean']:.2f} / {s['p95']:.2f} / {s['max']:.2f}"]
            row += [f"{s['inside']['p95']:.2f} / {s['outside']['p95']:.2f}"] * (k == 4)
            row += [_vol(rec)] * (k >= 3)
        row.append(reason(by_run[0][n]) if n in by_run[0] else "")
        lines.append("| " + " | ".join(row) + " |")
    return "\n".join(lines) + "\n"
