#!/usr/bin/env bash
# The hcs graph split across three test hosts (network namespaces on a private subnet,
# hcs_sim_tools.netns_rig), with the cross-host failures of test/test_multihost.py.
#   sudo ./scripts/multihost.sh [pytest args]      (root: ip netns)
#   ./scripts/multihost.sh clean                   remove a dead rig's namespaces (hcsrig*)
# DDS inside the rig uses profiles generated from config/fastdds_vessel.xml; the host's own
# processes keep scripts/env.sh's LOCALHOST discovery.
set -euo pipefail
ROOT="$(cd "$(dirname "$0")/.." && pwd)"
cd "$ROOT"
# shellcheck disable=SC1091
. scripts/env.sh >/dev/null
if [ "${1:-}" = clean ]; then exec python -m hcs_sim_tools.netns_rig clean --prefix hcsrig; fi
if [ "$(id -u)" != 0 ]; then echo "multihost.sh: needs root (ip netns)" >&2; exit 2; fi
HCS_MULTIHOST=1 exec python -m pytest -q -s -x test/test_multihost.py "$@"
