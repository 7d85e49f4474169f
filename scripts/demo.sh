#!/usr/bin/env bash
# The main job: the whole hcs graph against the simulated plant, recorded, with a report.
#
#   ./scripts/demo.sh [--scenario NAME] [--duration S] [--out DIR | --runs DIR] [--no-tuner] [--no-compensation]
#                     [--live [--allow-commands]]   (Foxglove bridge + operator page on 127.0.0.1)
#
# Every node runs as its own process (what `ros2 run <pkg> <exe>` starts), configured
# by its YAML in config/ (the graph: src/hcs_sim_tools/hcs_sim_tools/graph_spec.py).
# The CAN bus is a python-can-remote server on 127.0.0.1. Each run gets a new folder,
# runs/<UTC time>/ (runs/latest links to the newest; --runs DIR for another parent),
# or --out DIR, which must not hold a run: DIR/run.mcap, summary.json, report.png, logs/.
set -euo pipefail
ROOT="$(cd "$(dirname "$0")/.." && pwd)"
cd "$ROOT"

SCENARIO=paper_case1
DURATION=60
ARGS=()
usage() { sed -n '2,11p' "$0" | sed 's/^# \{0,1\}//'; }
while [ $# -gt 0 ]; do
  case "$1" in
    --scenario) SCENARIO=${2:?--scenario needs a name}; shift 2 ;;
    --scenario=*) SCENARIO=${1#*=}; shift ;;
    --duration) DURATION=${2:?--duration needs seconds}; shift 2 ;;
    --duration=*) DURATION=${1#*=}; shift ;;
    --out) ARGS+=(--out "${2:?--out needs a folder}"); shift 2 ;;
    --out=*) ARGS+=(--out "${1#*=}"); shift ;;
    --runs) ARGS+=(--runs "${2:?--runs needs a folder}"); shift 2 ;;
    --runs=*) ARGS+=(--runs "${1#*=}"); shift ;;
    --no-tuner|--no-compensation|--live|--allow-commands) ARGS+=("$1"); shift ;;
    -h|--help) usage; exit 0 ;;
    *) echo "demo.sh: unknown option '$1'" >&2; usage >&2; exit 2 ;;
  esac
done
case "$DURATION" in ''|*[!0-9.]*) echo "demo.sh: --duration must be a number of seconds, got '$DURATION'" >&2; exit 2 ;; esac

if [ ! -f "config/scenarios/$SCENARIO.yaml" ]; then
  echo "demo.sh: unknown scenario '$SCENARIO'; valid: $(ls config/scenarios/*.yaml | xargs -n1 basename | sed 's/\.yaml$//' | tr '\n' ' ')" >&2
  exit 2
fi

./scripts/setup.sh
# shellcheck disable=SC1091
. scripts/env.sh

# starts the graph of graph_spec.hcs_graph, waits for every node's readiness signal,
# runs DURATION from then, stops it (the recorder last) and writes the report
exec python -m hcs_sim_tools.demo --scenario "$SCENARIO" --duration "$DURATION" ${ARGS[@]+"${ARGS[@]}"}
