# Plant ground truth, for scoring only (the controller never reads it).
# float64, SI, world frame, z up. header.stamp = the time of the sample.
std_msgs/Header header
float64 wave_elevation_m
float64 crane_tip_z_m
float64 crane_tip_vz_mps
float64 target_deck_z_m
float64 target_deck_vz_mps
float64 payload_z_m
float64 payload_vz_mps
# exactly payload_vz_mps - target_deck_vz_mps
float64 relative_velocity_mps
float64 rope_length_m
# positive paying out
float64 rope_speed_mps
float64 swing_alpha_rad
float64 swing_beta_rad
float64 load_pressure_pa
float64 rope_tension_n
float64 spool_position
bool rope_slack
float64 sim_time_s
