# Crane-vessel motion from the MRU, as decoded by mru_driver.
# World frame, z up, SI units. Angles small-angle (eq. 5 T_O).
std_msgs/Header header
float64 heave_m
float64 heave_rate_mps
float64 heave_accel_mps2
float64 roll_rad
float64 pitch_rad
float64 roll_rate_radps
float64 pitch_rate_radps
# true when every frame of the sample passed DLC/range/counter/checksum checks
# and the device status bits report OK
bool valid
# raw device status bits (see config/hcs.dbc, MRU_* frames); 0 = OK
uint8 status
