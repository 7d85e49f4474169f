# Winch and sensor state, as decoded by winch_sensor_driver. SI, z up.
std_msgs/Header header
float64 drum_speed_radps
float64 rope_length_m
# positive paying out (payload going down relative to the crane tip)
float64 rope_speed_mps
# payload-to-target-deck vertical velocity as the sensor measures it
# (payload_vz - deck_vz; lowering at 0.3 m/s relative is -0.3)
float64 relative_velocity_mps
float64 load_pressure_pa
float64 supply_pressure_pa
bool valid
# raw status bits of the sensors; 0 = OK
uint8 status
# boom-tip range sensor (optional): vertical range crane tip - target deck and its
# rate (crane_tip_vz - target_deck_vz; > 0 opening); valid false when absent, stale
# or faulty (it never makes `valid` false)
float64 deck_range_m
float64 deck_range_rate_mps
bool deck_range_valid
