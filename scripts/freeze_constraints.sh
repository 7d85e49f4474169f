#!/usr/bin/env bash
# Regenerate constraints.txt (the full pinned set) from a clean venv built from
# requirements.txt. Names come from *.dist-info METADATA, not `pip freeze` (which also
# lists egg-info folders shipped inside the ROS wheels).
set -euo pipefail
ROOT="$(cd "$(dirname "$0")/.." && pwd)"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
"${PYTHON:-python3}" -m venv "$tmp/venv"
"$tmp/venv/bin/pip" install -q -r "$ROOT/requirements.txt" 2>&1 | { grep -v "^WARNING: Location" || true; }
"$tmp/venv/bin/python" - "$ROOT/constraints.txt" <<'PY'
import re, sys, sysconfig
from importlib.metadata import distributions
pins = {}
for d in distributions():
    name = re.sub(r'[-_.]+', '-', d.metadata['Name']).lower()
    if name not in ('pip', 'setuptools', 'wheel'):
        pins[name] = d.version
with open(sys.argv[1], 'w') as f:
    f.write("# Full pinned set (generated from a venv's *.dist-info names; see scripts/freeze_constraints.sh)\n")
    f.writelines(f'{k}=={v}\n' for k, v in sorted(pins.items()))
print(f'{len(pins)} pins written to {sys.argv[1]}')
PY
