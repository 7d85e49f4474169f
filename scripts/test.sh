#!/usr/bin/env bash
# The test command: setup if needed, then pytest over test/ and every package's tests.
#   ./scripts/test.sh              everything
#   ./scripts/test.sh -k codec     extra arguments go to pytest
set -euo pipefail
ROOT="$(cd "$(dirname "$0")/.." && pwd)"
cd "$ROOT"
./scripts/setup.sh
# shellcheck disable=SC1091
. scripts/env.sh
echo "test.sh: ROS_DOMAIN_ID=$ROS_DOMAIN_ID ROS_AUTOMATIC_DISCOVERY_RANGE=$ROS_AUTOMATIC_DISCOVERY_RANGE"
rc=0
python -m pytest "$@" || rc=$?
# pytest exits 5 when nothing was collected: that is a failure here, not a pass.
exit "$rc"
