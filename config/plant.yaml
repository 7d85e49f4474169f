# hcs plant parameters (hcs_plant_sim). SI units, carried in the key names.
# Every value carries its source: "paper" = Sun et al., Table 1 / text; otherwise the
# assumption and why. Sizing of motor, drum and gear: see the block at the end and
# hcs_plant_sim/sizing.py (numbers recomputed by `python -m hcs_plant_sim.sizing`).
gravity_mps2: 9.81                          # source: standard gravity

payload:
  mass_kg: 30000.0                          # source: paper Table 1, load mass 30 t

rope:
  # 48 mm 6x36 IWRC steel wire, single fall: MBL ~1.6 MN (safety factor ~5 at 30 t),
  # metallic area 1.1e-3 m^2, rope modulus 1.0e+11 Pa -> EA = 1.1e+8 N.
  axial_stiffness_n: 1.1e+8                  # source: assumption, EA of a 48 mm wire rope (manufacturer tables)
  damping_time_s: 0.006                     # source: assumption, Kelvin-Voigt c = eta*EA/L; ~3 % axial damping ratio at 22 m / 30 t (steel wire 2-5 %)
  slack_threshold_n: 0.0                    # source: definition, tension <= this is reported as slack rope
  max_length_m: 300.0                       # source: assumption, drum capacity (paying out stops there)
  min_length_m: 0.5                         # source: assumption, two-block limit: the payload at the boom-tip sheave (hoisting stops there)

winch:
  drum_radius_m: 0.6                        # source: assumption, D/d = 25 for 48 mm rope (EN 13001 / DNV-ST-0378 minimum 18-25)
  drum_inertia_kgm2: 2000.0                 # source: assumption, ~9 t steel drum + rope, thin shell J = m r^2 / 2... incl. flanges
  gear_ratio: 30.0                          # source: sizing (see end of file): planetary gearbox between motors and drum
  motor_displacement_m3prad: 5.0e-4         # source: sizing: D_m = 3.14 l/rev (e.g. 2 x 1.57 l/rev motors), eq. (13)-(14)
  motor_inertia_kgm2: 0.5                   # source: assumption, J_1 of eq. (14): motors + gear input shaft
  viscous_damping_nms_per_rad: 2.0          # source: assumption, B_t of eq. (14) at the motor shaft (~1 % of rated torque at rated speed)
  friction_static_n: 3000.0                 # source: assumption, eq. (12) mu_s*f_n lumped as a rope-side force (~1 % of 30 t pull: drum bearings + gear)
  friction_dynamic_n: 2000.0                # source: assumption, eq. (12) mu_d*f_n lumped, rope side
  stribeck_static_velocity_mps: 0.005       # source: assumption, eq. (12) v_s
  stribeck_dynamic_velocity_mps: 0.02       # source: assumption, eq. (12) v_d
  brake_holding_force_n: 1.5e+6             # source: assumption, brake capacity as rope pull: 5 x static load, above load + the drive's full pull (294 kN + c_r x 320 bar = 1.09 MN) with margin

valve:
  natural_frequency_hz: 80.0                # source: paper Table 1
  damping_ratio: 0.8                        # source: paper Table 1
  rated_flow_m3ps: 0.05                     # source: sizing, 3000 l/min at full spool (peak flow from the accumulator)
  rated_pressure_drop_pa: 1.8e+7             # source: sizing, p_s - p_L at full spool hoisting the 30 t load (300 - 118 bar)
  laminar_pressure_pa: 2.0e+5                # source: assumption, orifice law regularised (linear) below 2 bar for a well-posed Jacobian
  command_timeout_s: 0.1                    # source: assumption, servo amplifier drives the spool to 0 after 100 ms without SERVO_CMD

hydraulics:
  bulk_modulus_pa: 1.0e+9                    # source: assumption, effective beta_e of eq. (13) incl. hoses (oil 1.4e+9 Pa, hoses reduce it)
  trapped_volume_m3: 0.02                   # source: assumption, V_t of eq. (13): motor chambers + 2 x 15 m of DN50 lines
  leakage_m3ps_per_pa: 1.0e-12              # source: assumption, C_s1 of eq. (13): 0.7 l/min at 118 bar
  pump_flow_m3ps: 0.0166667                 # source: paper Table 1, hydraulic system flow 1000 l/min
  pump_cutoff_pressure_pa: 3.2e+7            # source: assumption, pressure-compensated pump: flow falls to 0 over the last 10 bar below 320 bar
  pump_cutoff_band_pa: 1.0e+6                # source: assumption, compensator regulation band
  accumulator_volume_m3: 1.0                # source: paper Table 1, storage capacity of accumulator 1000 l
  accumulator_precharge_pa: 2.0e+7           # source: assumption, gas precharge 200 bar (0.9 x minimum working pressure is usual)
  accumulator_initial_pa: 3.0e+7             # source: assumption, charged to 300 bar at start
  polytropic_index: 1.4                     # source: assumption, adiabatic nitrogen (fast cycling)
  balance_valve_pressure_pa: 2.0e+6          # source: paper Table 1, pressure of balance valve 20 bar

# Sizing (sizing.py reproduces it):
#   load pull T = m g = 294 kN; drum torque T r = 177 kNm; rope-side displacement
#   c_r = i_g D_m / r = 0.025 m^3 per m of rope; static load pressure T / c_r = 118 bar.
#   Pump (1000 l/min) alone -> 0.67 m/s mean rope speed; valve at full spool
#   (3000 l/min from the 1000 l accumulator) -> 2.0 m/s hoisting, ~3 m/s paying out.
#   Needed in paper_case1/2: |setpoint| 0.3 m/s + peak relative heave velocity <= ~1 m/s;
#   level5_lowering: 0.13 + <= 1.5 m/s. Motor speed at 2 m/s: 955 rpm.
#   Hydraulic stiffness at the rope c_r^2 4 beta / V_t = 1.25e+8 N/m (>> rope EA/L), drum-
#   local hydraulic mode ~22 Hz, valve 80 Hz: both far above the 0.1-0.25 Hz waves.

# Vessels: RAO per DOF (see vessel.py): gain (m/m or rad/m of wave amplitude),
# phase_rad, omega_n_radps (0 = flat RAO), zeta. Offsets in the vessel frame I_M
# (x fore, y port, z up; origin at the vessel centre o_M), eq. (4).
crane_vessel:
  # A ~100 m crane vessel: heavy, low heave natural frequency, highly damped in heave.
  surge: {gain: 0.2, phase_rad: 1.5708, omega_n_radps: 0.0, zeta: 0.0}      # source: assumption, typical crane-vessel RAO shape
  sway: {gain: 0.1, phase_rad: 1.5708, omega_n_radps: 0.0, zeta: 0.0}       # source: assumption, head seas: small sway
  heave: {gain: 1.0, phase_rad: 0.0, omega_n_radps: 0.6, zeta: 0.4}         # source: assumption, heave natural period ~10.5 s, follows long waves (RAO -> 1)
  roll: {gain: 0.008, phase_rad: 0.0, omega_n_radps: 0.45, zeta: 0.1}       # source: assumption, roll period ~14 s, 0.46 deg/m at low frequency
  pitch: {gain: 0.015, phase_rad: -1.5708, omega_n_radps: 0.65, zeta: 0.3}  # source: assumption, pitch period ~9.7 s, 0.86 deg/m
  yaw: {gain: 0.0, phase_rad: 0.0, omega_n_radps: 0.0, zeta: 0.0}           # source: assumption, heading kept by DP
  crane_tip_m: [25.0, 0.0, 35.0]            # source: assumption, boom tip 25 m fore of o_M, 35 m above it, over the supply vessel
  mru_m: [25.0, 0.0, 3.0]                   # source: assumption, MRU at the crane pedestal below the tip
  mass_kg: 8.0e+6                            # source: assumption, eq. (6) m of an ~100 m crane vessel (force-driven mode only)
  cm_x_m: 0.0                               # source: assumption, eq. (6) x_CM
  cm_z_m: 2.0                               # source: assumption, eq. (6) z_CM
  i4_kgm2: 3.0e+9                            # source: assumption, eq. (6) roll inertia (radius of gyration ~0.35 B)
  i5_kgm2: 5.0e+9                            # source: assumption, eq. (6) pitch inertia (~0.25 L)
  i6_kgm2: 5.5e+9                            # source: assumption, eq. (6) yaw inertia
  i46_kgm2: 0.0                             # source: assumption, eq. (6) product of inertia (symmetric ship)

target_vessel:
  # An ~80 m platform supply vessel: lighter, heave natural period ~5 s.
  surge: {gain: 0.3, phase_rad: 1.5708, omega_n_radps: 0.0, zeta: 0.0}      # source: assumption
  sway: {gain: 0.2, phase_rad: 1.5708, omega_n_radps: 0.0, zeta: 0.0}       # source: assumption
  heave: {gain: 1.0, phase_rad: 0.0, omega_n_radps: 1.2, zeta: 0.3}         # source: assumption, PSV heave period ~5.2 s
  roll: {gain: 0.03, phase_rad: 0.0, omega_n_radps: 0.8, zeta: 0.1}         # source: assumption, PSV roll period ~8 s, 1.7 deg/m
  pitch: {gain: 0.03, phase_rad: -1.5708, omega_n_radps: 1.0, zeta: 0.3}    # source: assumption, 1.7 deg/m
  yaw: {gain: 0.0, phase_rad: 0.0, omega_n_radps: 0.0, zeta: 0.0}           # source: assumption
  deck_point_m: [-15.0, 2.0, 2.0]           # source: assumption, landing spot on the aft deck, 2 m above o_M
  wave_phase_lag_rad: 0.6                   # source: assumption, ~30 m along the wave direction at 0.45 rad/s (k x); long-crested sea
  deck_clearance_m: 3.0                     # source: assumption, default height of the payload above the deck at the start when a scenario gives none
