# Controller state, one per control period.
std_msgs/Header header
# same sign convention as relative_velocity_mps (lowering = negative)
float64 setpoint_mps
float64 measurement_mps
float64 error_mps
# normalised spool command actually sent, [-1, 1]
float64 output
float64 p_term
float64 i_term
float64 d_term
float64 ff_term
float64 kp
float64 ki
float64 kd
bool compensating
# IDLE, ARMED, COMPENSATING, HOLD, FAULT, STOP
string mode
# bit set, see FAULT_* constants
uint32 fault_flags
string[] faults
uint32 gains_revision
float64 loop_period_s
uint64 missed_periods

uint32 FAULT_MRU_TIMEOUT=1
uint32 FAULT_SENSOR_TIMEOUT=2
uint32 FAULT_NON_FINITE=4
uint32 FAULT_INVALID_STATUS=8
uint32 FAULT_ROPE_LENGTH=16
uint32 FAULT_ROPE_SPEED=32
uint32 FAULT_OVER_PRESSURE=64
uint32 FAULT_ESTOP=128
uint32 FAULT_BAD_SETPOINT=256
uint32 FAULT_ACTUATOR=1024
