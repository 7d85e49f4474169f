# Irregular sea: JONSWAP preset sea_state_3 (Hs 1.25 m, Tp 6.5 s), hold the 30 t load
# at constant height above the deck (set point 0), then HOLD on the brake.
name: jonswap_ss3
description: "JONSWAP preset sea_state_3 (Hs 1.25 m, Tp 6.5 s), 30 t kept still relative to the deck, HOLD at 150 s"
duration_s: 180.0
seed: 7
sea:
  type: jonswap
  preset: sea_state_3
payload_mass_kg: 30000.0
initial_rope_length_m: 15.0
deck_clearance_m: 8.0
setpoint_mps: 0.0
setpoint_ramp_mps2: 0.15
controller_timeline:
  - {t_s: 0.0, mode: ARMED}
  - {t_s: 2.0, mode: COMPENSATING}
  - {t_s: 150.0, mode: HOLD}
sensors: realistic              # config/sensors.yaml: MRU, encoder, pressure, boom-tip range; no relative-velocity sensor at sea
