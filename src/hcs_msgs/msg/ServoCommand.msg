# Normalised servo-valve spool command. +1 = full spool opening in the hoisting
# direction (drives the payload up, rope_speed_mps < 0); -1 = full paying out.
std_msgs/Header header
float64 spool_command
# controller mode when the command was computed (IDLE, ARMED, COMPENSATING, HOLD, FAULT, STOP)
string mode
# receive time (ROS clock, ns) of the sensor frame this command was computed from: the
# header.stamp of the triggering WinchState; 0 when no fresh measurement triggered the
# step (timer step, mode change, E-stop). The servo driver reports send time minus this
# as the input-to-output latency of the control stack on /diagnostics.
int64 measurement_stamp_ns
# Command authority (CONTRACTS.md). The controller's random non-zero 64-bit token, drawn
# at start; the servo driver takes a new token only in ARMED while its own output is safe
# (spool 0, brake engaged) and refuses every other token (counted, FAULT latched).
uint64 authority_token
# +1 per command of that token, from 1; a gap or a repeat is refused (FAULT latched)
uint64 sequence
# RESET requests the controller accepted since it started; an increase from the token
# in authority clears the servo driver's latched trip (not in COMPENSATING)
uint32 reset_count
