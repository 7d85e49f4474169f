#!/usr/bin/env bash
# The main job: the whole hcs graph against the simulated plant, recorded, with a report.
#
#   ./scripts/demo.sh [--scenario NAME] [--duration S] [--out DIR] [--no-tuner] [--no-compensation]
#
# Every node runs as its own process (what `ros2 run <pkg> <exe>` starts), configured
# by its YAML in config/. The CAN bus is a python-can-remote server on 127.0.0.1.
# Writes DIR/run.mcap, DIR/summary.json, DIR/report.png and DIR/logs/*.log.
set -euo pipefail
ROOT="$(cd "$(dirname "$0")/.." && pwd)"
cd "$ROOT"

SCENARIO=paper_case1
DURATION=60
OUT=runs/latest
TUNER=1
COMPENSATION=1
usage() { sed -n '2,9p' "$0" | sed 's/^# \{0,1\}//'; }
while [ $# -gt 0 ]; do
  case "$1" in
    --scenario) SCENARIO=${2:?--scenario needs a name}; shift 2 ;;
    --scenario=*) SCENARIO=${1#*=}; shift ;;
    --duration) DURATION=${2:?--duration needs seconds}; shift 2 ;;
    --duration=*) DURATION=${1#*=}; shift ;;
    --out) OUT=${2:?--out needs a folder}; shift 2 ;;
    --out=*) OUT=${1#*=}; shift ;;
    --no-tuner) TUNER=0; shift ;;
    --no-compensation) COMPENSATION=0; shift ;;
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

# The scenario file is the operator's plan: validated before anything starts, and
# its setpoint handed to the controller (the operator's set speed).
if ! SP=$(python -c "
import sys
from hcs_common.config import ConfigError
from hcs_plant_sim.scenario import load_scenario
try:
    s = load_scenario(sys.argv[1])
except (ConfigError, FileNotFoundError) as exc:
    sys.exit(f'demo.sh: {exc}')
print(s.setpoint_mps, s.setpoint_ramp_mps2)
" "$SCENARIO"); then exit 2; fi
read -r SETPOINT_MPS SETPOINT_RAMP <<<"$SP"

mkdir -p "$OUT/logs"
OUT="$(cd "$OUT" && pwd)"
rm -f "$OUT"/run*.mcap "$OUT/summary.json" "$OUT/report.png"
LOGS="$OUT/logs"
BIN="$ROOT/install/lib"
CAN_PORT=$(python -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
CAN_URL="ws://127.0.0.1:$CAN_PORT/"
CANP=(-p can_interface:=remote -p "can_channel:=$CAN_URL")

NAMES=()
PIDS=()
declare -A DIED=()
STOPPING=0

start() {  # start NAME CMD... ; log to $LOGS/NAME.log, own process group
  local name=$1; shift
  setsid "$@" >"$LOGS/$name.log" 2>&1 < /dev/null &
  NAMES+=("$name"); PIDS+=("$!")
}

check_alive() {
  local i
  for i in "${!PIDS[@]}"; do
    local n=${NAMES[$i]}
    [ -n "${DIED[$n]:-}" ] && continue
    if ! kill -0 "${PIDS[$i]}" 2>/dev/null; then
      wait "${PIDS[$i]}" 2>/dev/null && DIED[$n]=0 || DIED[$n]=$?
      if [ "$n" != mode_client ] || [ "${DIED[$n]}" != 0 ]; then
        echo "demo.sh: node '$n' exited (code ${DIED[$n]}) during the run; log: $LOGS/$n.log" >&2
      fi
    fi
  done
}

stop_all() {  # SIGINT every group (recorder last), wait, escalate; no orphans
  [ "$STOPPING" = 1 ] && return
  STOPPING=1
  local i pid n deadline
  for i in "${!PIDS[@]}"; do
    [ "${NAMES[$i]}" = recorder ] || [ "${NAMES[$i]}" = can_server ] && continue
    kill -INT -- "-${PIDS[$i]}" 2>/dev/null || true
  done
  for sig in INT TERM KILL; do
    deadline=$((SECONDS + 8))
    while [ $SECONDS -lt $deadline ]; do
      local alive=0
      for i in "${!PIDS[@]}"; do
        n=${NAMES[$i]}
        [ "$n" = recorder ] || [ "$n" = can_server ] && continue
        kill -0 "${PIDS[$i]}" 2>/dev/null && alive=1
      done
      [ $alive = 0 ] && break
      sleep 0.2
    done
    [ $alive = 0 ] && break
    for i in "${!PIDS[@]}"; do
      n=${NAMES[$i]}
      [ "$n" = recorder ] || [ "$n" = can_server ] && continue
      kill -"$sig" -- "-${PIDS[$i]}" 2>/dev/null || true
    done
  done
  # the recorder last, so it sees the final messages, then the CAN server
  for n in recorder can_server; do
    for i in "${!PIDS[@]}"; do
      [ "${NAMES[$i]}" = "$n" ] || continue
      pid=${PIDS[$i]}
      kill -INT -- "-$pid" 2>/dev/null || true
      for _ in $(seq 1 75); do kill -0 "$pid" 2>/dev/null || break; sleep 0.2; done
      kill -KILL -- "-$pid" 2>/dev/null || true
    done
  done
  wait 2>/dev/null || true
}
on_signal() { echo; echo "demo.sh: interrupted, stopping the graph" >&2; stop_all; exit 130; }
trap on_signal INT TERM
trap stop_all EXIT

echo "demo.sh: scenario=$SCENARIO duration=${DURATION}s out=$OUT tuner=$TUNER compensation=$COMPENSATION"
echo "demo.sh: ROS_DOMAIN_ID=$ROS_DOMAIN_ID, discovery $ROS_AUTOMATIC_DISCOVERY_RANGE, CAN $CAN_URL"

# python-can-remote behind hcs_can.sim.server (GIL interval, SCHED_FIFO), on 127.0.0.1 only
start can_server python -m hcs_can.sim.server -c "hcs$CAN_PORT" -H 127.0.0.1 -p "$CAN_PORT"
for _ in $(seq 1 100); do
  python - "$CAN_PORT" <<'EOF' && break
import socket, sys
s = socket.socket(); s.settimeout(0.2)
sys.exit(0 if s.connect_ex(('127.0.0.1', int(sys.argv[1]))) == 0 else 1)
EOF
  sleep 0.1
done

start recorder "$BIN/hcs_bag/recorder" --ros-args --params-file config/recorder.yaml -p "output:=$OUT/run.mcap"
start plant_sim "$BIN/hcs_plant_sim/plant_sim" --ros-args --params-file config/plant_sim.yaml -p "scenario:=$SCENARIO" "${CANP[@]}"
start mru_driver "$BIN/hcs_drivers/mru_driver" --ros-args --params-file config/mru_driver.yaml "${CANP[@]}"
start winch_sensor_driver "$BIN/hcs_drivers/winch_sensor_driver" --ros-args --params-file config/winch_sensor_driver.yaml "${CANP[@]}"
start servo_driver "$BIN/hcs_drivers/servo_driver" --ros-args --params-file config/servo_driver.yaml "${CANP[@]}"
CTRL_ARGS=(-p "setpoint_mps:=$SETPOINT_MPS" -p "setpoint_ramp_mps2:=$SETPOINT_RAMP")
[ "$COMPENSATION" = 0 ] && CTRL_ARGS+=(-p open_loop:=true)
start controller "$BIN/hcs_controller/controller" --ros-args --params-file config/controller.yaml \
  --params-file config/sim_overrides.yaml "${CTRL_ARGS[@]}"
if [ "$TUNER" = 1 ]; then
  start tuner "$BIN/hcs_ga_tuner/tuner" --ros-args --params-file config/tuner.yaml -p "scenario:=$SCENARIO"
fi
start mode_client "$BIN/hcs_sim_tools/mode_client" --scenario "$SCENARIO" --ros-args --params-file config/mode_client.yaml

# The duration counts from when the plant and the control path are up: each of them logs
# its scheduling line once built, just before it spins. On a slow machine nine Python
# processes importing rclpy and numpy at once take many seconds (8 s seen here).
T_UP0=$(date +%s.%N)
for _ in $(seq 1 1200); do
  check_alive
  waiting=()
  for n in plant_sim mru_driver winch_sensor_driver servo_driver controller; do
    [ -n "${DIED[$n]:-}" ] && continue
    grep -q 'scheduling: ' "$LOGS/$n.log" 2>/dev/null || waiting+=("$n")
  done
  [ ${#waiting[@]} = 0 ] && break
  sleep 0.1
done
if [ ${#waiting[@]} != 0 ]; then
  echo "demo.sh: not up after 120 s: ${waiting[*]} (logs in $LOGS)" >&2
fi
echo "demo.sh: graph up after $(python -c "print(f'{$(date +%s.%N) - $T_UP0:.1f}')") s"

END=$(python -c "import time; print(time.monotonic() + $DURATION)")
while python -c "import sys, time; sys.exit(0 if time.monotonic() < $END else 1)"; do
  check_alive
  sleep 1
done
check_alive
echo "demo.sh: ${DURATION}s done, stopping the graph"
stop_all
trap - EXIT

FAILED=()
for n in "${!DIED[@]}"; do
  if [ "$n" = mode_client ] && [ "${DIED[$n]}" = 0 ]; then continue; fi
  FAILED+=("$n")
done

REPORT_RC=0
if ls "$OUT"/run*.mcap >/dev/null 2>&1; then
  "$BIN/hcs_bag/report" "$OUT/run.mcap" --out "$OUT" --print > "$LOGS/report.log" 2>&1 || REPORT_RC=$?
  cat "$LOGS/report.log"
else
  echo "demo.sh: no MCAP was written (recorder log: $LOGS/recorder.log)" >&2
  REPORT_RC=1
fi

echo "demo.sh: outputs in $OUT: $(cd "$OUT" && ls run*.mcap summary.json report.png 2>/dev/null | tr '\n' ' ')"
if [ ${#FAILED[@]} -gt 0 ]; then
  for n in "${FAILED[@]}"; do
    echo "demo.sh: FAILED: node '$n' died during the run (exit ${DIED[$n]}); log: $LOGS/$n.log" >&2
  done
  exit 1
fi
if [ "$REPORT_RC" != 0 ]; then
  echo "demo.sh: FAILED: report exited $REPORT_RC (log: $LOGS/report.log)" >&2
  exit 1
fi
exit 0
