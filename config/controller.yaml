# Parameters of the `controller` node (hcs_controller/controller) and the settings of
# hcs_controller.law.HeaveControlLaw (the same keys). Types, ranges and meaning of
# every key: src/hcs_controller/hcs_controller/settings.py. SI units in the names.
controller:
  ros__parameters:
    # --- PID of eq. (15), parallel form u = kp*e + ki*int(e) + kd*de/dt, e in m/s.
    # Default gains: see "Default gains" at the end of this file.
    kp: 0.1
    ki: 10.0
    kd: 0.05
    kd_rope_length_ref_m: 20.0     # kd is the gain at 20 m and scales with the rope length
    antiwindup: back_calculation
    tracking_time_constant_s: 0.05
    i_clamp_min: -1.0
    i_clamp_max: 1.0
    error_deadband_mps: 0.0
    derivative_on: measurement
    derivative_filter_tc_s: 0.04
    # --- output: normalised spool command, +1 = full opening hoisting
    output_limit: 1.0
    max_output_step: 0.02          # per control period: 4 /s at 200 Hz, i.e. rope acceleration <= K x 4 ~ 1 g (paying out faster than g slackens the rope)
    # --- setpoint: relative velocity payload - deck, lowering < 0 (paper Table 1: 0.3 m/s)
    setpoint_mps: -0.3
    setpoint_ramp_mps2: 0.15
    setpoint_filter_tc_s: 0.3      # rounds the ramp corners so they do not ring the rope mode
    # --- feedforward of the tip-to-deck motion (feedforward.py): on by default with the
    # boom-tip range sensor (demo paper_case1: ratio 0.955 without, 0.991 with it)
    feedforward_enabled: true
    feedforward_gain: 1.0
    feedforward_source: deck_range # boom-tip range rate to the deck (sees both vessels); falls back
                                   # to the MRU tip velocity wherever the range sensor is not valid
    feedforward_filter_tc_s: 0.0
    ff_lever_arm_x_m: 0.0
    ff_lever_arm_y_m: 0.0
    rope_speed_gain_mps: 2.97      # K: rope speed per unit of the law's command, both ways (the loop gain, see below)
    spool_hoist_speed_mps: 2.01    # rope speed at full spool hoisting / paying out (valve_gain.py; config/plant.yaml
    spool_payout_speed_mps: 2.97   # sizing, 30 t at 300 bar: p_s - p_L vs p_s + p_L - p_bv across the orifice)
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
    realtime_priority: 50          # SCHED_FIFO of the process (hcs_common.realtime); 0 = time-shared

# Default gains (kp 0.1, ki 10, kd 0.05 at 20 m rope, kd scheduled ~ rope length,
# derivative filter 0.04 s, on the measurement): chosen on the plant core by batch sweeps
# of HeaveControlLaw WITH a transport delay in the loop, because the real graph has one
# (sensor frame -> CAN -> driver -> DDS -> controller -> DDS -> servo driver -> CAN:
# ./scripts/bench.sh loop). What limits them is the payload's axial mode on the elastic
# rope, w0 = sqrt(EA / (L m)): 15.6 rad/s at 15 m, 13.3 at 20 m, 7 at 75 m, 2-4 % damped;
# K = 2.6 m/s spool -> relative velocity.
#   - kd damps that mode; Routh on s^3 + (2 z w0 + K w0^2 kd) s^2 + w0^2 (1 + K kp) s
#     + K w0^2 ki asks ki < w0^2 kd (1 + K kp). w0^2 ~ 1/L, so kd ~ L keeps the margin at
#     every rope length (kd_rope_length_ref_m); a kd fixed for the long rope over-drives
#     the short one.
#   - The earlier set (kp 0.5, ki 20, kd 0.2 fixed) scored 0.977 / 0.986 in the paper
#     cases with zero delay but went unstable with one control period (5 ms) of delay:
#     in the real graph it limit-cycled at the rope mode (demo ratio 0.23). This set keeps
#     0.953 / 0.973 with 0 and 15 ms of delay (fails at 25 ms).
# Measured with these gains (plant core, 180 s): compensation ratio paper_case1 0.953,
# paper_case2 0.973, jonswap_ss4 0.950; calm-sea setpoint step: overshoot 0 %, settling
# 2.6 s; in the sea (superposition, evaluation.py) 2.5 % / 0.4 %; steady-state error
# 0.3 % / 0.2 %. level5_lowering is not stable with these gains (rope passes 48 m, the
# pendulum resonance of the 13.9 s sea) -- see the README.
# Feedforward of the crane tip is off by default: the supply vessel heaves coherently
# with the crane vessel in these scenarios, so cancelling the tip alone leaves the
# feedback a larger disturbance (paper_case1 0.977 -> 0.972, paper_case2 0.986 ->
# 0.961); with a fixed target it helps (0.977 -> 0.996 and 0.987 -> 0.995).
