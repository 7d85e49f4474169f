# Parameters of mode_client (hcs_controller/mode_client), the operator tool for the
# controller's mode service. See src/hcs_sim_tools/hcs_sim_tools/mode_client.py.
mode_client:
  ros__parameters:
    service_timeout_s: 10.0   # wait this long for /hcs/controller/set_mode and its answer
    retry_period_s: 0.2       # a refused timeline step is retried this often (until the next step is due)
    clock: sim                # timeline clock: sim (/hcs/sim/truth sim_time_s) or wall
