"""Where a benchmark's result goes: its JSON file (runs/bench/NAME.json) and a table on
stdout (scripts/bench/docs.py builds docs/benchmarks.md from the JSON files)."""
from __future__ import annotations

import json
from pathlib import Path


def write_result(path: Path, result: dict, table: str) -> None:
    """Write `result` as JSON to `path` (its folder made if missing), print `table` and
    the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(result, indent=2) + '\n')
    print(table)
    print(f'\nwrote {path}')
