# The servo driver's state and the amplifier's feedback (SERVO_STATUS), published by the
# servo driver on every SERVO_STATUS frame and at once on a latch or authority change.
std_msgs/Header header
# a trip latched in the servo driver (spool 0, brake engaged until RESET)
bool latched
# why: watchdog, estop, estop_silent, second_source, sequence, no_token (empty: none)
string latch_reason
# the last SERVO_CMD frame sent (IDLE, ARMED, COMPENSATING, HOLD, FAULT, STOP)
string mode_sent
float64 spool_sent
bool brake_released_sent
# a controller's token is in authority
bool authority_bound
# commands refused (wrong or missing token, sequence gap or repeat)
uint64 commands_refused
# SERVO_STATUS received within the driver's amp_status_timeout_s
bool amp_seen
bool amp_fault_latched
bool amp_watchdog_tripped
bool amp_brake_engaged
float64 amp_spool_position
