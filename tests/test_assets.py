"""Asset resolution and `make assets` (download + convert), against a local HTTP mirror built from
the real shared assets; the network is never used."""
import copy
import functools
import hashlib
import http.server
import threading
from pathlib import Path

import pytest
import trimesh

from mango_jax import assets
from mango_jax.assets import manifest as dl
from mango_jax.assets.cli import main as assets_main

MANIFEST = assets.load_manifest()
ENTRIES = {e["path"]: e for e in MANIFEST["files"]}
SHARED = assets.asset_root()


def sha(b: bytes) -> str:
    return hashlib.sha256(b).hexdigest()


class _Handler(http.server.SimpleHTTPRequestHandler):
    requests: list = []

    def log_message(self, *args):  # keep pytest output clean
        pass

    def do_GET(self):
        type(self).requests.append(self.path)
        super().do_GET()


@pytest.fixture
def mirror(tmp_path):
    """(base_url, root dir, request log) of an HTTP server on 127.0.0.1 serving ``root``."""
    root = tmp_path / "mirror"
    root.mkdir()
    handler = type("H", (_Handler,), {"requests": []})
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0),
                                             functools.partial(handler, directory=str(root)))
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    yield f"http://127.0.0.1:{server.server_address[1]}", root, handler.requests
    server.shutdown()
    server.server_close()


def publish(root: Path, entry: dict, data: bytes) -> None:
    p = root / entry["repo"] / entry["commit"] / entry["upstream"]
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_bytes(data)


def test_manifest_and_splits_are_consistent():
    assert len(assets.all_objects()) == 87
    paths = set(ENTRIES)
    for name in assets.all_objects():
        ds, obj = name.split("+")
        assert f"objects/{ds}/{obj}/{obj}.ply" in paths
    kinds = {tuple(sorted(e["conversion"])) for e in MANIFEST["files"]}
    assert kinds <= {(), ("decimate_to_faces",), ("decimate_to_faces", "format"), ("rewrite",)}


def test_download_verbatim_rewrite_and_decimation(mirror, tmp_path):
    base, root, requests = mirror
    man = {"files": []}
    # 1. Files stored verbatim: the upstream bytes are the shared bytes, real manifest entries.
    verbatim = [p for p, e in ENTRIES.items() if not e["conversion"] and p.startswith("hands/allegro")][:2]
    for p in verbatim:
        publish(root, ENTRIES[p], (SHARED / p).read_bytes())
        man["files"].append(ENTRIES[p])
    # 2. The URDF whose mesh paths were rewritten: rebuild an upstream-style file with package://.
    urdf = next(e for e in MANIFEST["files"] if "rewrite" in e["conversion"])
    pkg = urdf["conversion"]["rewrite"].split("->")[0].strip()
    shared_urdf = (SHARED / urdf["path"]).read_bytes()
    upstream_urdf = shared_urdf.replace(b'filename="', b'filename="' + pkg.encode())
    assert upstream_urdf != shared_urdf
    e = dict(urdf, upstream_sha256=sha(upstream_urdf))
    publish(root, e, upstream_urdf)
    man["files"].append(e)
    # 3. An object published upstream as STL (per-face vertices), decimated below its face count.
    obj = ENTRIES["objects/contactdb/hammer/hammer.ply"]
    src = trimesh.load(SHARED / obj["path"], force="mesh")
    assert src.is_watertight and len(src.faces) > 400
    stl = trimesh.exchange.stl.export_stl(src)
    e = dict(obj, upstream_sha256=sha(stl), conversion={"decimate_to_faces": 400, "format": "ply_binary"})
    publish(root, e, stl)
    man["files"].append(e)

    dest = tmp_path / "assets"
    recs = {r["path"]: r for r in assets.download(dest, base_url=base, manifest=man, progress=False)}
    for p in verbatim:
        assert (dest / p).read_bytes() == (SHARED / p).read_bytes()
    assert (dest / urdf["path"]).read_bytes() == shared_urdf  # reproduces the shared sha256
    assert recs[urdf["path"]]["matches_shared"]
    out = trimesh.load(dest / obj["path"], force="mesh")
    assert 300 <= len(out.faces) <= 400
    assert out.is_watertight  # vertices merged before decimation, so no cracks
    assert out.volume == pytest.approx(src.volume, rel=0.05)
    assert (dest / obj["path"]).read_bytes()[:3] == b"ply" and b"binary_little_endian" in (
        dest / obj["path"]).read_bytes()[:200]
    assert recs[obj["path"]]["faces_upstream"] == len(src.faces)
    assert (dest / "splits" / "benchmark.json").read_bytes() == assets.SPLITS_PATH.read_bytes()
    # Resume: everything valid is kept, nothing is fetched again.
    n = len(requests)
    recs2 = assets.download(dest, base_url=base, manifest=man, progress=False)
    assert [r["status"] for r in recs2] == ["kept"] * len(man["files"]) and len(requests) == n
    # A damaged file is fetched again.
    (dest / verbatim[0]).write_bytes(b"damaged")
    recs3 = assets.download(dest, base_url=base, manifest=man, progress=False)
    assert recs3[0]["status"] == "written" and len(requests) == n + 1
    # The CLI entry point with the package manifest over the same mirror.
    assert assets_main(["download", "--out", str(tmp_path / "cli"), "--base-url", base,
                        "--only", verbatim[1]]) == 0
    assert (tmp_path / "cli" / verbatim[1]).read_bytes() == (SHARED / verbatim[1]).read_bytes()


def test_corrupt_upstream_names_the_file(mirror, tmp_path):
    base, root, _ = mirror
    e = ENTRIES[next(p for p, e in ENTRIES.items() if not e["conversion"] and p.endswith(".obj"))]
    data = bytearray((SHARED / e["path"]).read_bytes())
    data[len(data) // 2] ^= 0xFF
    publish(root, e, bytes(data))
    with pytest.raises(assets.AssetError) as err:
        assets.download(tmp_path / "a", base_url=base, manifest={"files": [e]}, progress=False)
    assert e["path"] in str(err.value) and "sha256" in str(err.value)
    assert "--base-url" in str(err.value)
    assert not (tmp_path / "a" / e["path"]).exists()


def test_failed_download_names_file_and_fix(mirror, tmp_path):
    base, _, _ = mirror  # nothing published: 404
    e = copy.deepcopy(ENTRIES["hands/allegro/allegro.urdf"])
    with pytest.raises(assets.AssetError) as err:
        dl._fetch(dl._entry_url(e, base), e["path"], retries=1)
    msg = str(err.value)
    assert e["path"] in msg and "404" in msg and "rerun" in msg
    assert assets_main(["download", "--out", str(tmp_path / "b"), "--base-url", base,
                        "--only", "hands/allegro/allegro.urdf"]) == 1


def test_only_pattern_matching_nothing():
    with pytest.raises(assets.AssetError, match="matches no file"):
        assets.download("unused", only="nothing/*", progress=False)


def test_missing_asset_names_file_and_fix(tmp_path, monkeypatch):
    (tmp_path / "hands").mkdir()
    monkeypatch.setenv("MANGO_ASSETS", str(tmp_path))
    with pytest.raises(assets.AssetError) as err:
        assets.object_path("ycb+banana")
    assert str(tmp_path / "objects" / "ycb" / "banana" / "banana.ply") in str(err.value)
    assert "make assets" in str(err.value)
    with pytest.raises(KeyError, match="unknown object"):
        assets.object_path("ycb+no_such_object")
    monkeypatch.setenv("MANGO_ASSETS", str(tmp_path / "nope"))
    with pytest.raises(assets.AssetError, match="MANGO_ASSETS"):
        assets.asset_root()


def test_file_sha256_matches_manifest_for_shared_assets():
    for p in ["hands/allegro/allegro.urdf", "objects/ycb/banana/banana.ply"]:
        assert assets.file_sha256(SHARED / p) == ENTRIES[p]["sha256"]
