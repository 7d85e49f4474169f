#!/usr/bin/env bash
# Operability envelope over a JONSWAP grid on a Dask cluster (hcs_sim_tools.operability):
#   ./scripts/operability.sh [--hs 0.5:3:6] [--tp 5:10:6] [--heading 0,45,90] [--duration 180]
#                            [--scheduler tcp://HOST:PORT] [--compare-serial] [--out runs/operability]
# Default: a LocalCluster of 2 workers on 127.0.0.1. Writes OUT/envelope.json and OUT/envelope.png.
set -euo pipefail
ROOT="$(cd "$(dirname "$0")/.." && pwd)"
cd "$ROOT"
# shellcheck disable=SC1091
. scripts/env.sh >/dev/null
exec python -m hcs_sim_tools.operability "$@"
