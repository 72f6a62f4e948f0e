"""Atomic file writes: a reader never sees a half-written file, a killed job leaves none behind."""
from __future__ import annotations

import contextlib
import os
import re
import tempfile
from pathlib import Path


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike):
    """Yield a temporary path beside ``path`` (same suffix, so writers pick the format); on success
    it replaces ``path``, on error it is removed."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=path.suffix)
    os.close(fd)
    try:
        yield Path(tmp)
        os.chmod(tmp, 0o644)  # mkstemp makes 0600; outputs are shared data files
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def atomic_write(path: str | os.PathLike, data: bytes | str) -> None:
    """Write bytes (or UTF-8 text) to ``path`` atomically."""
    with atomic_path(path) as tmp:
        tmp.write_bytes(data.encode() if isinstance(data, str) else data)


class OutputPathError(ValueError):
    """An output path that cannot be written (read-only, a file where a folder belongs)."""


class BadFileError(ValueError):
    """An input file that is not what its reader expects (wrong format, missing arrays)."""


def ensure_writable(path: str | os.PathLike, what: str, is_dir: bool = True) -> Path:
    """Create ``path`` (a folder) or the parent of ``path`` (a file) and probe that a file can be
    written there, so a job fails before its work, not after it. Raises OutputPathError naming
    the path and the fix."""
    path = Path(path)
    folder = path if is_dir else path.parent
    try:
        if folder.exists() and not folder.is_dir():
            raise NotADirectoryError(f"{folder} is a file")
        folder.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(dir=folder, prefix=".write-probe.")
        os.close(fd)
        os.unlink(probe)
    except OSError as e:
        anc = folder
        while not anc.exists() and anc != anc.parent:
            anc = anc.parent
        fix = (f"{anc} is a file, not a folder: choose another location" if anc.is_file() else
               f"choose a writable location or fix the permissions of {anc}")
        raise OutputPathError(f"cannot write the {what} at {path} ({e.strerror or e}); {fix}") from None
    return path


# atomic_path's temp names: "." + final name + "." + mkstemp's 8 random characters + suffix
_TEMP = re.compile(r"^\.(?P<final>.+)\.[A-Za-z0-9_]{8}(?P<suffix>\.[^.]+)?$")


def remove_stale_temps(folder: str | os.PathLike) -> int:
    """Remove the hidden temp files (``.name.XXXX.suffix``) that a job killed during an
    :func:`atomic_path` write left in ``folder``; returns how many. Call it only where no other
    writer is active (at the start of a run that owns ``folder``)."""
    n = 0
    folder = Path(folder)
    if not folder.is_dir():
        return 0
    for p in folder.iterdir():
        m = _TEMP.match(p.name)
        if m and p.is_file() and m["final"].endswith(m["suffix"] or ""):
            p.unlink(missing_ok=True)
            n += 1
    return n


def load_npz(path: str | os.PathLike, keys: tuple[str, ...] = (), what: str = "npz file") -> dict:
    """Read an npz into a dict of arrays, without pickles. A missing file, a file that is not an
    npz (text, a plain .npy) or one without ``keys`` raises one error naming the file, the
    problem and the fix (FileNotFoundError / BadFileError)."""
    import zipfile

    import numpy as np
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{what} {path} does not exist")
    try:
        z = np.load(path, allow_pickle=False)
    except (ValueError, OSError, EOFError, zipfile.BadZipFile) as e:
        # numpy's own message for a non-npz suggests allow_pickle: wrong cause, unsafe fix
        raise BadFileError(f"{what} {path} is not a readable .npz archive ({type(e).__name__}); "
                           "write it with numpy.savez / savez_compressed") from None
    if not isinstance(z, np.lib.npyio.NpzFile):
        raise BadFileError(f"{what} {path} holds a single array (.npy format), not an .npz archive "
                           f"of named arrays; save it with numpy.savez(path, {', '.join(f'{k}=...' for k in keys) or 'name=array'})")
    with z:
        missing = [k for k in keys if k not in z.files]
        if missing:
            raise BadFileError(f"{what} {path} lacks the array(s) {missing} (it has {sorted(z.files)}); "
                               f"it needs {list(keys)}")
        try:
            return {k: z[k] for k in z.files}
        except (ValueError, OSError, EOFError, zipfile.BadZipFile) as e:
            raise BadFileError(f"{what} {path} is damaged or holds object arrays ({type(e).__name__}: "
                               f"{str(e).split('allow_pickle')[0].strip()}); rewrite it with numpy.savez") from None
