"""Is the missing material of a decomposition its 32-vertex bound? -> JSON (experiments/results/).

For each object: the committed decomposition (CoACD, hulls simplified to 32 vertices by a
farthest-point subset, ``objects.bounded_hull``), the same CoACD run with a 256-vertex bound
(CoACD runs here unless cached: ~15 s per object), and those 256-vertex hulls simplified to 32
vertices greedily (repeatedly add the vertex farthest outside the current hull): the surface
distance (mm) of each, split into inside (material added) and outside (material missing).

Usage: python experiments/fidelity_vertex_bound.py NAME ... [--out PATH]
"""
import argparse
import datetime
import json
import shlex
import sys
from pathlib import Path

import numpy as np
import trimesh
from tqdm import tqdm

from mango_jax import objects
from mango_jax.eval.records import git_commit
from mango_jax.objects import fidelity, shapes

WIDE = objects.DecompositionConfig(max_vertices_per_hull=256)


def greedy_hull(points: np.ndarray, k: int) -> trimesh.Trimesh:
    """Convex hull of at most k of the points [N,3]: from a tetrahedron of extremes, add the
    point farthest outside the current hull until k (it bounds the outside error greedily)."""
    v = np.asarray(trimesh.convex.convex_hull(points).vertices, np.float64)
    if len(v) <= k:
        return trimesh.convex.convex_hull(v)
    idx = [int(np.argmax(np.linalg.norm(v - v.mean(0), axis=1)))]
    idx.append(int(np.argmax(np.linalg.norm(v - v[idx[0]], axis=1))))
    idx.append(int(np.argmax(np.linalg.norm(np.cross(v - v[idx[0]], v[idx[1]] - v[idx[0]]), axis=1))))
    normal = np.cross(v[idx[1]] - v[idx[0]], v[idx[2]] - v[idx[0]])
    idx.append(int(np.argmax(np.abs((v - v[idx[0]]) @ normal))))
    while len(idx) < k:
        n, off = shapes.hull_planes(trimesh.convex.convex_hull(v[idx]))
        out = (v @ n.T - off).max(1)
        out[idx] = -np.inf
        if out.max() <= 0:
            break
        idx.append(int(np.argmax(out)))
    return trimesh.convex.convex_hull(v[idx])


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("names", nargs="+")
    p.add_argument("--out", type=Path, default=Path("experiments/results/fidelity_vertex_bound.json"))
    p.add_argument("--n-surface", type=int, default=20000)
    args = p.parse_args()
    commit = git_commit()
    rows = []
    for name in tqdm(args.names, desc="vertex bound", unit="obj"):
        obj = objects.load_object(name)
        samples = objects.surface_samples(obj, args.n_surface, seed=0)[0]
        wide = objects.convex_decomposition(obj, WIDE)
        sets = {"fps32 (committed)": objects.convex_decomposition(obj),
                "v256": wide, "greedy32 of v256": [greedy_hull(h.vertices, 32) for h in wide]}
        row = dict(name=name)
        for label, hulls in sets.items():
            s = fidelity.surface_distance(samples, hulls)
            row[label] = dict(hulls=len(hulls), max_vertices=max(len(h.vertices) for h in hulls),
                              mean=s["mean"], p95=s["p95"], max=s["max"],
                              inside_p95=s["inside"]["p95"], outside_p95=s["outside"]["p95"])
        rows.append(row)
    doc = dict(date=datetime.date.today().isoformat(), commit=commit, machine="2-core CPU (shared)",
               command="python experiments/fidelity_vertex_bound.py " + shlex.join(sys.argv[1:]),
               wide_decomposition=dict(WIDE.__dict__, key=WIDE.key()), rows=rows)
    args.out.write_text(json.dumps(doc, indent=1) + "\n")
    for r in rows:
        print(r["name"], {k: (v["p95"], v["inside_p95"], v["outside_p95"]) for k, v in r.items() if k != "name"})
    return 0


if __name__ == "__main__":
    sys.exit(main())
