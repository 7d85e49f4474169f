#!/usr/bin/env bash
# The one entry point for benchmarks: ./scripts/bench.sh NAME [args]
# Runs scripts/bench/NAME.py, which prints a table and writes runs/bench/NAME.json.
#   ./scripts/bench.sh docs   regenerates docs/benchmarks.md and the README's headline
#                             table from runs/bench/*.json (scripts/bench/docs.py, no ROS)
set -euo pipefail
ROOT="$(cd "$(dirname "$0")/.." && pwd)"
cd "$ROOT"
names=$(ls scripts/bench/*.py 2>/dev/null | xargs -n1 basename 2>/dev/null | sed 's/\.py$//' | grep -v -e '^_' -e '^docs$' | tr '\n' ' ')
if [ $# -lt 1 ]; then echo "usage: $0 NAME [args]; NAME is one of: $names; or: $0 docs" >&2; exit 2; fi
name=$1; shift
if [ "$name" = docs ]; then exec python3 scripts/bench/docs.py "$@"; fi
if [ ! -f "scripts/bench/$name.py" ]; then
  echo "bench.sh: unknown benchmark '$name'; valid: $names" >&2; exit 2
fi
./scripts/setup.sh >/dev/null
# shellcheck disable=SC1091
. scripts/env.sh
mkdir -p runs/bench
exec python "scripts/bench/$name.py" "$@"
