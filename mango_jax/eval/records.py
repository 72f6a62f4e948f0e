"""Results from records: every benchmark writes a JSON record, and RESULTS.md's tables are
regenerated from the committed records, so no number can drift from the run that made it.

A record (``<dir>/<name>.json``): date, commit, device, command, config, ``columns`` and ``rows``
(the table), and free-form ``numbers``. In RESULTS.md a block::

    <!-- record:NAME -->
    ...generated...
    <!-- /record:NAME -->

is replaced by the record's table and its provenance line (``python -m mango_jax results``, or
``make results``). Text outside the blocks is left alone.
"""
from __future__ import annotations

import datetime
import json
import re
import subprocess
from pathlib import Path

from mango_jax.assets.fileio import atomic_write

BLOCK = re.compile(r"(<!-- record:(?P<name>[\w.+-]+) -->\n)(?P<body>.*?)(<!-- /record:(?P=name) -->)", re.S)


def git_commit(cwd: str | Path = ".") -> str:
    try:
        out = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=cwd, capture_output=True,
                             text=True, timeout=10)
        dirty = subprocess.run(["git", "status", "--porcelain", "--", "mango_jax", "experiments"],
                               cwd=cwd, capture_output=True, text=True, timeout=10)
        return (out.stdout.strip() or "unknown") + ("+uncommitted" if dirty.stdout.strip() else "")
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def write_record(path: str | Path, *, command: str, device: str, columns: list[str], rows: list[list],
                 config: dict | None = None, numbers: dict | None = None, commit: str | None = None,
                 date: str | None = None, note: str = "") -> Path:
    """Write one record atomically (every row has one cell per column)."""
    bad = [r for r in rows if len(r) != len(columns)]
    if bad:
        raise ValueError(f"record {path}: rows {bad[:2]} do not have {len(columns)} cells")
    rec = dict(date=date or datetime.date.today().isoformat(), commit=commit or git_commit(),
               device=device, command=command, config=config or {}, columns=columns, rows=rows,
               numbers=numbers or {}, note=note)
    path = Path(path)
    atomic_write(path, json.dumps(rec, indent=1) + "\n")
    return path


def _cell(v) -> str:
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def markdown_table(columns: list[str], rows: list[list]) -> str:
    """A markdown table: a header of ``columns``, then one line per row (cells by ``_cell``)."""
    lines = ["| " + " | ".join(columns) + " |", "|" + " --- |" * len(columns)]
    return "\n".join(lines + ["| " + " | ".join(_cell(c) for c in row) + " |" for row in rows])


def render(rec: dict) -> str:
    lines = [markdown_table(rec["columns"], rec["rows"])]
    prov = f"{rec['date']}, commit {rec['commit']}, {rec['device']}: `{rec['command']}`"
    lines += ["", prov + (f". {rec['note']}" if rec.get("note") else "")]
    return "\n".join(lines) + "\n"


def regenerate(results_md: str | Path, records_dir: str | Path) -> list[str]:
    """Replace every record block of ``results_md`` from ``records_dir``; returns the names done.
    A block naming a missing record raises ValueError (nothing is written)."""
    results_md, records_dir = Path(results_md), Path(records_dir)
    text = results_md.read_text()
    done = []

    def sub(m):
        path = records_dir / f"{m['name']}.json"
        if not path.is_file():
            raise ValueError(f"{results_md} names record {m['name']!r}, but {path} does not exist")
        done.append(m["name"])
        return m.group(1) + render(json.loads(path.read_text())) + m.group(4)

    new = BLOCK.sub(sub, text)
    if new != text:
        atomic_write(results_md, new)
    return done
