"""Results from records: RESULTS.md blocks are regenerated from JSON records, text outside stays."""
from __future__ import annotations

import pytest

from mango_jax.eval import records


def test_blocks_regenerate_from_records_and_missing_ones_fail(tmp_path):
    rec_dir = tmp_path / "records"
    records.write_record(rec_dir / "speed.json", command="make bench", device="2-core CPU",
                         columns=["hand", "grasps/s"], rows=[["barrett", 41.25], ["allegro", 12.0]],
                         commit="abc1234", date="2026-12-15")
    md = tmp_path / "RESULTS.md"
    md.write_text("intro\n<!-- record:speed -->\nstale 99.9\n<!-- /record:speed -->\noutro\n")
    assert records.regenerate(md, rec_dir) == ["speed"]
    text = md.read_text()
    assert "stale" not in text and "| barrett | 41.25 |" in text and text.startswith("intro\n")
    assert "2026-12-15, commit abc1234, 2-core CPU: `make bench`" in text and text.endswith("outro\n")
    assert records.regenerate(md, rec_dir) == ["speed"] and md.read_text() == text   # idempotent
    md.write_text("<!-- record:gone -->\n<!-- /record:gone -->\n")
    with pytest.raises(ValueError, match="names record 'gone'"):
        records.regenerate(md, rec_dir)
    with pytest.raises(ValueError, match="do not have 2 cells"):
        records.write_record(rec_dir / "bad.json", command="x", device="y", columns=["a", "b"], rows=[[1]])
