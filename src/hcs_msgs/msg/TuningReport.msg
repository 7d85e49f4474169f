# One report per GA generation from the tuner.
std_msgs/Header header
uint32 generation
uint64 evaluations
float64 best_fitness
float64 best_kp
float64 best_ki
float64 best_kd
float64 mean_fitness
float64 std_fitness
float64 worst_fitness
uint32 population_size
# sea state estimated over the sliding window
float64 sea_dominant_freq_radps
float64 sea_amplitude_m
float64 active_fitness
bool applied
string reason
float64 active_kp
float64 active_ki
float64 active_kd
