# Paper section 3.2: level 3 sea, 9.3 s wave period, 1.2 m wave height, 22 m cable:
# the resonant length (pendulum period 2 pi sqrt(22/9.81) = 9.4 s). Winch held on the
# brake (no compensation): shows the swing angles alpha, beta of Fig. 5.
name: level3_resonance
description: "Section 3.2: level 3 sea, T 9.3 s, H 1.2 m, 22 m rope (resonant length), winch locked"
duration_s: 180.0
seed: 3
sea:
  type: harmonic
  height_m: 1.2
  omega_radps: 0.6756             # 2 pi / 9.3 s
  phase_rad: 0.0
  random_B_m: 0.03
  random_band_radps: 0.1
  random_components: 16
payload_mass_kg: 30000.0
initial_rope_length_m: 22.0
deck_clearance_m: 10.0
setpoint_mps: 0.0
setpoint_ramp_mps2: 0.1
controller_timeline:
  - {t_s: 0.0, mode: IDLE}
sensors: realistic              # config/sensors.yaml: MRU, encoder, pressure, boom-tip range; no relative-velocity sensor at sea
