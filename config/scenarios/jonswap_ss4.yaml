# Irregular sea: JONSWAP, sea state 4 (Hs 2.5 m, Tp 8 s, gamma 3.3), lowering 30 t at 0.3 m/s.
name: jonswap_ss4
description: "JONSWAP Hs 2.5 m, Tp 8 s, gamma 3.3 (sea state 4), 30 t lowered at 0.3 m/s relative"
duration_s: 180.0
seed: 4
sea:
  type: jonswap
  hs_m: 2.5
  tp_s: 8.0
  gamma: 3.3
  n_components: 128
payload_mass_kg: 30000.0
initial_rope_length_m: 20.0
deck_clearance_m: 60.0
setpoint_mps: -0.3
setpoint_ramp_mps2: 0.15
controller_timeline:
  - {t_s: 0.0, mode: ARMED}
  - {t_s: 2.0, mode: COMPENSATING}
sensors: realistic              # config/sensors.yaml: MRU, encoder, pressure, boom-tip range; no relative-velocity sensor at sea
