"""The CI check: the committed results/ tables are what `make tables` makes from the committed records
(results/records/*.jsonl), byte for byte, and nothing else of theirs is committed."""

from __future__ import annotations

from pathlib import Path

from dy3dgs.report import tables

REPO = Path(__file__).resolve().parents[2]
RESULTS = REPO / "results"


def test_committed_tables_regenerate_byte_for_byte_from_committed_records(tmp_path):
    out = tmp_path / "results"
    written = tables.make_tables([str(RESULTS / "records")], out)
    names = sorted(p.relative_to(out).as_posix() for p in written)
    stale = []
    for name in names:
        committed = RESULTS / name
        assert committed.is_file(), f"results/{name} is not committed: run `make tables` and commit it"
        if committed.read_bytes() != (out / name).read_bytes():
            stale.append(name)
    assert not stale, (f"results/{', results/'.join(stale)} differ from what the committed records give: run "
                       "`make tables` (after `make export-records ...` for new runs) and commit results/")
    # every committed table file is one that make_tables writes (no table left over from records that are gone)
    committed_tables = sorted(p.name for p in RESULTS.iterdir() if p.suffix in (".csv", ".tex"))
    assert committed_tables == sorted(n for n in names if n.endswith((".csv", ".tex")))
