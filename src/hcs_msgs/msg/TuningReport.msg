# One report per GA generation from the tuner.
std_msgs/Header header
uint32 generation
uint64 evaluations
# *_objective: the GA's objective J (objective.py, lower is better), not its selection
# fitness f(i) of eq. (16). best: the best so far in this run (with its gains); mean, std,
# worst: over this generation's population
float64 best_objective
float64 best_kp
float64 best_ki
float64 best_kd
float64 mean_objective
float64 std_objective
float64 worst_objective
uint32 population_size
# sea state estimated over the sliding window
float64 sea_dominant_freq_radps
float64 sea_amplitude_m
# J of the controller's active gains on the same model
float64 active_objective
bool applied
string reason
float64 active_kp
float64 active_ki
float64 active_kd
