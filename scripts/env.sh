# Source this file (". scripts/env.sh"); every hcs script does, and no ROS
# process of this repo starts without it.
#   - keeps DDS discovery on this machine (no multicast out of eth0),
#   - gives this shell its own ROS_DOMAIN_ID, held by a lock file for as long as
#     the shell or any child lives, so a test run and a demo never see each other,
#   - puts the venv back on AMENT_PREFIX_PATH (install/setup.bash drops it).
# A real vessel deployment sets ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET explicitly
# (see README, "On a vessel"); it is never the default here.
HCS_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
export HCS_ROOT
export HCS_CONFIG_DIR="${HCS_CONFIG_DIR:-$HCS_ROOT/config}"
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
export RMW_IMPLEMENTATION="${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}"
# UDP on 127.0.0.1 only, no shared memory (why: the comment in the file)
export FASTRTPS_DEFAULT_PROFILES_FILE="${FASTRTPS_DEFAULT_PROFILES_FILE:-$HCS_CONFIG_DIR/fastdds_localhost.xml}"
export PYTHONUNBUFFERED=1
export MPLBACKEND=Agg

hcs_venv_ok() { [ -x "$HCS_ROOT/.venv/bin/python" ] && [ -f "$HCS_ROOT/install/setup.bash" ]; }

if hcs_venv_ok; then
  # shellcheck disable=SC1091
  . "$HCS_ROOT/.venv/bin/activate"
  _hcs_u=$(set -o | awk '$1=="nounset"{print $2}')
  set +u  # colcon's setup.bash is not set -u safe
  # shellcheck disable=SC1091
  . "$HCS_ROOT/install/setup.bash"
  [ "$_hcs_u" = on ] && set -u
  export AMENT_PREFIX_PATH="$HCS_ROOT/install:$VIRTUAL_ENV"
  # the hcs command (src/hcs_cli; colcon installs its console script there)
  case ":$PATH:" in *":$HCS_ROOT/install/lib/hcs_cli:"*) ;; *) export PATH="$HCS_ROOT/install/lib/hcs_cli:$PATH";; esac
  # stale Fast DDS shared-memory files of SIGKILLed processes break later graphs
  python -m hcs_sim_tools.dds_shm -v || true
fi

# ROS_DOMAIN_ID: keep a caller's choice, else take the first free one in 10..99.
if [ -z "${ROS_DOMAIN_ID:-}" ]; then
  for _hcs_id in $(seq 10 99); do
    exec {HCS_DOMAIN_FD}>"/tmp/hcs-ros-domain-$_hcs_id.lock"
    if flock -n "$HCS_DOMAIN_FD"; then
      export ROS_DOMAIN_ID=$_hcs_id
      export HCS_DOMAIN_FD
      break
    fi
    exec {HCS_DOMAIN_FD}>&-
  done
  [ -n "${ROS_DOMAIN_ID:-}" ] || { echo "env.sh: no free ROS_DOMAIN_ID in 10..99" >&2; return 1 2>/dev/null || exit 1; }
fi
unset _hcs_id _hcs_u
