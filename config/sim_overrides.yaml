# Overrides that demo.sh and the whole-graph tests load after config/controller.yaml.
#
# config/controller.yaml keeps the deployment default of the input watchdogs (3
# control periods = 15 ms at 200 Hz). Here the whole graph -- plant, CAN server,
# three drivers, controller, recorder, tuner: ten Python processes -- shares a
# 2-core machine with whatever else runs on it, and the scheduler alone delays a
# sensor frame by tens of milliseconds now and then (./scripts/bench.sh loop
# measures it). A watchdog trip is a latched HOLD, so on this machine the demo
# relaxes the watchdogs to 100 ms; the watchdog paths themselves are tested with
# their real timeouts in test/test_faults_*.py.
controller:
  ros__parameters:
    mru_timeout_s: 0.1
    sensor_timeout_s: 0.1
