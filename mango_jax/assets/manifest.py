"""``make assets`` (host side): download, verify and convert the manifest's files.

Downloads every manifest file from its pinned upstream commit, checks the upstream sha256 and
applies the recorded conversion with the project's own code. Decimation output depends on the
trimesh / fast-simplification versions, so a converted mesh is checked by its recorded face
bound and validity, and whether it is byte-identical to the shared copy is only reported.
"""
from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

from mango_jax.assets.fileio import atomic_write
from mango_jax.assets.paths import MANIFEST_PATH, SPLITS_PATH
from mango_jax.assets.resolve import AssetError

UPSTREAM_BASE = "https://raw.githubusercontent.com"
STATE_FILE = ".mango_assets.json"  # sha256 of each file this tool wrote (resume check)
_DOWNLOAD_FIX = ("check the network (or a proxy via $HTTPS_PROXY), or pass --base-url to a mirror "
                 "laid out as <base>/<repo>/<commit>/<path>; rerun to resume (finished files are kept)")


def load_manifest(path: Path | None = None) -> dict:
    """The asset manifest: ``files`` with path, url, upstream_sha256, sha256, conversion."""
    return json.loads(Path(path or MANIFEST_PATH).read_text())


def file_sha256(path: Path) -> str:
    """sha256 hex digest of a file's bytes."""
    import hashlib

    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _sha256_bytes(data: bytes) -> str:
    import hashlib

    return hashlib.sha256(data).hexdigest()


def _entry_url(entry: dict, base_url: str | None) -> str:
    if not base_url:
        return entry["url"]
    return f"{base_url.rstrip('/')}/{entry['repo']}/{entry['commit']}/{entry['upstream']}"


def _fetch(url: str, path: str, retries: int = 3, timeout: float = 60.0) -> bytes:
    import time
    import urllib.request

    err: Exception | None = None
    for attempt in range(retries):
        try:
            with urllib.request.urlopen(url, timeout=timeout) as r:
                return r.read()
        except Exception as e:  # URLError, HTTPError, timeouts: all retried, then reported
            err = e
            time.sleep(min(2.0 ** attempt, 5.0) * (attempt + 1 < retries))
    raise AssetError(f"download of {path} from {url} failed ({err}); {_DOWNLOAD_FIX}")


def _rewrite(data: bytes, rule: str, path: str) -> bytes:
    """Apply a ``'package://pkg/ -> relative'`` rule: mesh paths become relative to the URDF."""
    old, sep, new = (s.strip() for s in rule.partition("->"))
    if not sep or new != "relative" or not old.startswith("package://"):
        raise AssetError(f"{path}: unknown rewrite rule {rule!r} in the manifest; update mango_jax")
    return data.replace(old.encode(), b"")


def _decimate(data: bytes, entry: dict) -> tuple[bytes, dict]:
    """Load an upstream mesh (vertices merged, so decimation keeps it connected), decimate it to
    the recorded face count if above it, and export in the stored file's format."""
    import io

    import trimesh

    path, conv = entry["path"], entry["conversion"]
    src_type = entry["upstream"].rsplit(".", 1)[-1].lower()
    try:
        mesh = trimesh.load(io.BytesIO(data), file_type=src_type, force="mesh", process=True)
    except Exception as e:
        raise AssetError(f"{path}: upstream file {entry['url']} is not a readable mesh ({e}); "
                         "delete it and rerun, or report the manifest entry") from e
    faces_in = len(mesh.faces)
    target = int(conv["decimate_to_faces"])
    if faces_in > target:
        mesh = mesh.simplify_quadric_decimation(face_count=target)
    if len(mesh.faces) == 0 or len(mesh.faces) > target or not np.isfinite(mesh.vertices).all():
        raise AssetError(f"{path}: decimation produced {len(mesh.faces)} faces (bound {target}); "
                         "check the fast-simplification install")
    out_type = path.rsplit(".", 1)[-1].lower()
    if conv.get("format") == "ply_binary" or out_type == "ply":
        blob = trimesh.exchange.ply.export_ply(mesh, encoding="binary")
    elif out_type == "obj":
        blob = trimesh.exchange.obj.export_obj(mesh, include_normals=False, include_color=False,
                                               include_texture=False).encode()
    elif out_type == "stl":
        blob = trimesh.exchange.stl.export_stl(mesh)
    else:
        raise AssetError(f"{path}: cannot write decimated mesh as .{out_type}; update mango_jax")
    return blob, {"faces_upstream": faces_in, "faces": len(mesh.faces),
                  "watertight": bool(mesh.is_watertight)}


def convert(entry: dict, data: bytes) -> tuple[bytes, dict]:
    """Apply a manifest entry's ``conversion`` to the upstream bytes; returns (bytes, info)."""
    conv = entry.get("conversion") or {}
    unknown = set(conv) - {"decimate_to_faces", "format", "rewrite"}
    if unknown:
        raise AssetError(f"{entry['path']}: unknown conversion {sorted(unknown)}; update mango_jax")
    if "decimate_to_faces" in conv:
        return _decimate(data, entry)
    if "rewrite" in conv:
        return _rewrite(data, conv["rewrite"], entry["path"]), {}
    return data, {}


def download(dest: str | os.PathLike = "assets", only: str | None = None,
             base_url: str | None = None, manifest: dict | None = None,
             progress: bool = True) -> list[dict]:
    """Fetch, verify and convert the manifest's files into ``dest`` (resumable).

    only: fnmatch pattern on the stored path (e.g. ``'objects/ycb/*'``).
    base_url: mirror replacing ``https://raw.githubusercontent.com`` (``<base>/<repo>/<commit>/<path>``).
    Returns one record per file: path, status ('kept' | 'written'), and for converted files
    whether the result is byte-identical to the shared copy (``matches_shared``).
    Raises AssetError naming the file and the fix on a failed download or checksum mismatch.
    """
    import fnmatch

    from tqdm import tqdm

    dest = Path(dest).expanduser()
    manifest = manifest or load_manifest()
    entries = [e for e in manifest["files"] if not only or fnmatch.fnmatch(e["path"], only)]
    if not entries:
        raise AssetError(f"--only {only!r} matches no file of the manifest; "
                         "use a pattern such as 'objects/ycb/*'")
    state_path = dest / STATE_FILE
    state = json.loads(state_path.read_text()) if state_path.is_file() else {}
    records = []
    for e in tqdm(entries, desc="assets", unit="file", disable=not progress):
        target = dest / e["path"]
        if target.is_file():
            have = file_sha256(target)
            if have == e["sha256"] or have == state.get(e["path"], {}).get("sha256"):
                records.append({"path": e["path"], "status": "kept"})
                continue
        url = _entry_url(e, base_url)
        data = _fetch(url, e["path"])
        got = _sha256_bytes(data)
        if got != e["upstream_sha256"]:
            raise AssetError(f"{e['path']}: upstream file {url} has sha256 {got}, the manifest pins "
                             f"{e['upstream_sha256']}; the download is corrupt or the mirror serves "
                             "another version; rerun, or point --base-url at a faithful mirror")
        blob, info = convert(e, data)
        atomic_write(target, blob)
        sha = _sha256_bytes(blob)
        if not e.get("conversion") or "rewrite" in e["conversion"]:
            if sha != e["sha256"]:  # deterministic conversions must reproduce the shared copy
                target.unlink()
                raise AssetError(f"{e['path']}: converted file has sha256 {sha}, expected "
                                 f"{e['sha256']}; report this manifest entry")
        state[e["path"]] = {"sha256": sha, "upstream_sha256": got, **info}
        atomic_write(state_path, json.dumps(state, indent=1, sort_keys=True).encode())
        records.append({"path": e["path"], "status": "written", "matches_shared": sha == e["sha256"],
                        **info})
    for rel, src in (("manifest.json", MANIFEST_PATH), ("splits/benchmark.json", SPLITS_PATH)):
        if not (dest / rel).is_file() or (dest / rel).read_bytes() != src.read_bytes():
            atomic_write(dest / rel, src.read_bytes())
    return records
