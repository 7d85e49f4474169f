# Paper section 3.2: level 5 sea, 13.9 s wave period, 3 m wave height, lowering at
# 8 m/min (0.133 m/s) from 20 m to ~52 m of rope: the pendulum's resonant length for
# 13.9 s, g (13.9 / 2 pi)^2 = 48 m, is passed while the load descends towards the
# moving deck (Fig. 6). The paper shows it as a high-risk case: the crane tip's horizontal
# motion drives the pendulum at its resonant length and the swing grows to ~0.55 rad
# (0.81 without compensation); its vertical component then asks for more rope speed
# than the winch has (2.0 m/s hoisting, 3.0 paying out), and the spool saturates from
# ~211 s (rope ~49 m). Up to there the loop compensates (ratio 0.976); the figures of
# the whole run are those last 30 s (README, test_law_closed_loop.py).
name: level5_lowering
description: "Section 3.2: level 5 sea, T 13.9 s, H 3 m, lowering at 8 m/min through the resonant length"
duration_s: 240.0
seed: 5
sea:
  type: harmonic
  height_m: 3.0
  omega_radps: 0.4520             # 2 pi / 13.9 s
  phase_rad: 0.0
  random_B_m: 0.05
  random_band_radps: 0.1
  random_components: 16
payload_mass_kg: 30000.0
initial_rope_length_m: 20.0
deck_clearance_m: 40.0
setpoint_mps: -0.1333             # 8 m/min lowering relative to the deck
setpoint_ramp_mps2: 0.05
controller_timeline:
  - {t_s: 0.0, mode: ARMED}
  - {t_s: 2.0, mode: COMPENSATING}
sensors: realistic              # config/sensors.yaml: MRU, encoder, pressure, boom-tip range; no relative-velocity sensor at sea
