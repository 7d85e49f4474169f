# Paper section 5, experimental setup: 10 kg payload, desired relative speed 3 cm/s,
# deck moving at 0.5 Hz; controller off from 0 to 16 s, on from 16 s to 41 s (Fig. 15).
# The rig's crane is fixed (crane vessel RAOs 0); the "deck" is a heave platform
# (target heave RAO 1, flat). The winch is a small rig drive (plant_overrides); the
# paper used a servo motor, modelled here with the same hydraulic model scaled down.
name: bench_05hz
description: "Section 5 bench: 10 kg, 3 cm/s, deck heaving at 0.5 Hz (+/-5 cm), controller off 0-16 s, on 16-41 s"
duration_s: 41.0
seed: 0
sea:
  type: harmonic
  height_m: 0.1                   # platform stroke +/-5 cm (assumption: not given in the paper)
  omega_radps: 3.1416
  phase_rad: 0.0
payload_mass_kg: 10.0
initial_rope_length_m: 1.5
deck_clearance_m: 1.0
setpoint_mps: -0.03
setpoint_ramp_mps2: 0.05
controller_timeline:
  - {t_s: 0.0, mode: IDLE}
  - {t_s: 16.0, mode: COMPENSATING}
vessels:
  crane:
    surge: {gain: 0.0}
    sway: {gain: 0.0}
    heave: {gain: 0.0}
    roll: {gain: 0.0}
    pitch: {gain: 0.0}
    yaw: {gain: 0.0}
  target:
    surge: {gain: 0.0}
    sway: {gain: 0.0}
    heave: {gain: 1.0, omega_n_radps: 0.0, phase_rad: 0.0}
    roll: {gain: 0.0}
    pitch: {gain: 0.0}
    yaw: {gain: 0.0}
plant_overrides:
  rope:
    axial_stiffness_n: 5.0e+4     # 3 mm synthetic line (assumption)
    damping_time_s: 0.01
    max_length_m: 5.0
    min_length_m: 0.1
  winch:
    drum_radius_m: 0.05
    drum_inertia_kgm2: 0.005
    gear_ratio: 5.0
    motor_displacement_m3prad: 2.0e-6   # c_r = 2e-4 m^3/m
    motor_inertia_kgm2: 1.0e-5
    viscous_damping_nms_per_rad: 1.0e-4
    friction_static_n: 2.0
    friction_dynamic_n: 1.5
    brake_holding_force_n: 2500.0   # holds load + the drive's full pull (98 N + c_r x 90 bar = 1.9 kN)
  valve:
    rated_flow_m3ps: 2.0e-4       # 12 l/min -> ~1 m/s rope speed
    rated_pressure_drop_pa: 7.5e+6
  hydraulics:
    trapped_volume_m3: 2.0e-4
    leakage_m3ps_per_pa: 1.0e-14
    pump_flow_m3ps: 2.0e-4
    pump_cutoff_pressure_pa: 9.0e+6
    pump_cutoff_band_pa: 5.0e+5
    accumulator_volume_m3: 0.01
    accumulator_precharge_pa: 5.0e+6
    accumulator_initial_pa: 8.0e+6
    balance_valve_pressure_pa: 2.0e+5
sensors: bench                  # config/sensors.yaml: the rig keeps its payload-to-platform relative-velocity sensor
