#!/usr/bin/env bash
# The test command: setup if needed, then pytest over test/ and every package's tests.
#   ./scripts/test.sh              everything
#   ./scripts/test.sh -k codec     extra arguments go to pytest
set -euo pipefail
ROOT="$(cd "$(dirname "$0")/.." && pwd)"
cd "$ROOT"
./scripts/setup.sh
# headless Chromium (Debian's package) for test/test_live.py's operator-page test; installed
# once, skipped when present; without it that one test skips and says why
if ! command -v chromium >/dev/null 2>&1 && command -v apt-get >/dev/null 2>&1; then
  SUDO=""; [ "$(id -u)" = 0 ] || SUDO="sudo -n"
  echo "test.sh: installing chromium (apt-get) for the operator page test"
  $SUDO apt-get install -y chromium >/dev/null 2>&1 \
    || { $SUDO apt-get update >/dev/null 2>&1 && $SUDO apt-get install -y chromium >/dev/null 2>&1; } \
    || echo "test.sh: chromium could not be installed: test_live's page test will skip" >&2
fi
# shellcheck disable=SC1091
. scripts/env.sh
echo "test.sh: ROS_DOMAIN_ID=$ROS_DOMAIN_ID ROS_AUTOMATIC_DISCOVERY_RANGE=$ROS_AUTOMATIC_DISCOVERY_RANGE"
rc=0
python -m pytest "$@" || rc=$?
# pytest exits 5 when nothing was collected: that is a failure here, not a pass.
exit "$rc"
