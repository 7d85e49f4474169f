# Normalised servo-valve spool command. +1 = full spool opening in the hoisting
# direction (drives the payload up, rope_speed_mps < 0); -1 = full paying out.
std_msgs/Header header
float64 spool_command
# controller mode when the command was computed (IDLE, ARMED, COMPENSATING, HOLD, FAULT, STOP)
string mode
