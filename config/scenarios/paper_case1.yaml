# Paper section 4.3, Table 1, first sea condition: h_w = 0.5 m, f_w = 1.4 rad/s,
# lowering the 30 t load at 0.3 m/s relative to the supply vessel's deck.
name: paper_case1
description: "Table 1 case 1: h_w 0.5 m, f_w 1.4 rad/s, 30 t, lowering at 0.3 m/s relative to the deck"
duration_s: 180.0                 # Table 1 simulation time
seed: 1
sea:
  type: harmonic                  # eq. (2)
  height_m: 0.5                   # Table 1 h_w (crest to trough: f_a = 0.25 m)
  omega_radps: 1.4                # Table 1 f_w
  phase_rad: 0.0
  random_B_m: 0.02                # small band-limited random term B*xi of eq. (2)
  random_band_radps: 0.4
  random_components: 16
payload_mass_kg: 30000.0          # Table 1
initial_rope_length_m: 20.0
deck_clearance_m: 60.0            # room to lower 0.3 m/s x ~170 s
setpoint_mps: -0.3                # Table 1 desired relative velocity (lowering)
setpoint_ramp_mps2: 0.15
controller_timeline:
  - {t_s: 0.0, mode: ARMED}
  - {t_s: 2.0, mode: COMPENSATING}
sensors: realistic              # config/sensors.yaml: MRU, encoder, pressure, boom-tip range; no relative-velocity sensor at sea
