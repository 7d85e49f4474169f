# Parameters of the `controller` node (hcs_controller/controller) and the settings of
# hcs_controller.law.HeaveControlLaw (the same keys). Types, ranges and meaning of
# every key: src/hcs_controller/hcs_controller/settings.py. SI units in the names.
controller:
  ros__parameters:
    # --- PID of eq. (15), parallel form u = kp*e + ki*int(e) + kd*de/dt, e in m/s.
    # Default gains: see "Default gains" at the end of this file.
    kp: 1.0
    ki: 20.0
    kd: 0.0
    antiwindup: back_calculation
    tracking_time_constant_s: 0.05
    i_clamp_min: -1.0
    i_clamp_max: 1.0
    error_deadband_mps: 0.0
    derivative_on: measurement
    derivative_filter_tc_s: 0.02
    # --- output: normalised spool command, +1 = full opening hoisting
    output_limit: 1.0
    max_output_step: 0.05          # per control period (0.05 at 200 Hz = full scale in 0.1 s)
    # --- setpoint: relative velocity payload - deck, lowering < 0 (paper Table 1: 0.3 m/s)
    setpoint_mps: -0.3
    setpoint_ramp_mps2: 0.15
    # --- feedforward of the crane tip vertical velocity (MRU heave rate + lever arm x rates)
    feedforward_enabled: false
    feedforward_gain: 1.0
    feedforward_filter_tc_s: 0.0
    ff_lever_arm_x_m: 0.0
    ff_lever_arm_y_m: 0.0
    rope_speed_gain_mps: 1.0       # K: rope speed at full spool opening
    open_loop: false               # true = the uncompensated baseline (demo --no-compensation)
    # --- ROS shell
    loop_rate_hz: 200.0
    trigger: measurement
    watchdog_periods: 3.0
    mru_timeout_s: 0.0             # 0 = watchdog_periods / loop_rate_hz
    sensor_timeout_s: 0.0
    rope_length_min_m: 1.0
    rope_length_max_m: 200.0
    rope_speed_max_mps: 3.0
    load_pressure_max_pa: 35000000.0
    supply_pressure_max_pa: 35000000.0
    diagnostics_period_s: 1.0
