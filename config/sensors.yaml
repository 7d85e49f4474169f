# Sensor error models of the simulation (hcs_plant_sim.sensor_models), one `profiles`
# entry per scenario class, one section per sensor; every key is required (no defaults
# in code), units in the key names, a negative noise or an unknown key is a load error.
# A scenario names its profile (`sensors:` key of config/scenarios/NAME.yaml):
#   ideal      every error 0: what the plant computes (the figures before issue 14)
#   realistic  a sea-going crane: MRU, rope encoder, load pressure, boom-tip range sensor;
#              no relative-velocity sensor (nothing can tie a wire from a swinging load to
#              another vessel's deck)
#   bench      the paper's rig (section 5): the realistic sensors plus its direct
#              payload-to-platform relative-velocity wire sensor
# "source:" names where each value comes from; "assumption" marks a value no data sheet
# gives here (the sensitivity sweep of ./scripts/bench.sh control varies the main ones).
profiles:
  ideal:
    mru:
      heave_noise_m: 0.0
      heave_noise_fraction: 0.0
      heave_error_omega_radps: 0.6
      heave_bias_m: 0.0
      attitude_noise_rad: 0.0
      attitude_bias_rad: 0.0
      rate_noise_radps: 0.0
      latency_s: 0.0
      output_filter_tc_s: 0.0
    encoder:
      counts_per_rev: 0              # 0 = continuous (no quantisation)
      speed_window_s: 0.0            # 0 = the plant's own rope speed
    pressure:
      noise_pa: 0.0
    range:
      fitted: true
      rate_hz: 0.0                   # 0 = a fresh sample every control period
      noise_m: 0.0
      dropout_share: 0.0
      dropout_mean_s: 0.2
      max_range_m: 200.0
    relvel:
      fitted: true
      noise_mps: 0.0
  realistic:
    mru:
      heave_noise_m: 0.05            # source: Kongsberg Seatex MRU 5 / MRU H data sheet, heave accuracy 5 cm or 5 % whichever is highest
      heave_noise_fraction: 0.05     # source: the same data sheet line (5 % of the heave amplitude)
      heave_error_omega_radps: 0.6   # assumption: the heave filter's error sits in the wave band (0.4-1.5 rad/s); the rate error is its derivative (std ~ 0.6 x heave error)
      heave_bias_m: 0.0              # a heave filter is high-pass: no constant heave offset (the error above is zero-mean)
      attitude_noise_rad: 0.00035    # source: MRU 5 data sheet class, roll/pitch accuracy 0.02 deg RMS
      attitude_bias_rad: 0.0002      # assumption: mounting misalignment after calibration, ~0.01 deg
      rate_noise_radps: 0.0005       # assumption: gyro rate noise after the MRU's filter (~0.03 deg/s)
      latency_s: 0.005               # source: issue 14 ("a few ms"); the sweep covers 0-50 ms
      output_filter_tc_s: 0.005      # assumption: the MRU's own output low-pass (5 ms first order)
    encoder:
      counts_per_rev: 65536          # source: 16-bit single-turn absolute encoders on the drum shaft (e.g. Hengstler AC58 / Kuebler Sendix 58 data sheets: up to 16-17 bit)
      speed_window_s: 0.02           # assumption: the drive reports speed as the count difference over 20 ms
    pressure:
      noise_pa: 1.0e+5               # source: industrial pressure transmitters, accuracy 0.25-0.5 % of a 400 bar span (e.g. Hydac HDA 4000 data sheet: <= 0.5 % FS); taken as 1 bar RMS noise
    range:
      fitted: true
      rate_hz: 50.0                  # source: issue 14 ("a few tens of Hz"); laser distance sensors for long range offer 20-250 Hz (e.g. SICK DT1000, Dimetix DLS-C data sheets)
      noise_m: 0.003                 # source: long-range laser distance sensors, repeatability 1-3 mm on a natural target (SICK DT1000 / Dimetix data sheets); spray makes it worse: the dropouts below
      dropout_share: 0.1             # assumption: 10 % of the samples lost to spray and green water; the sweep covers 0-50 %
      dropout_mean_s: 0.2            # assumption: dropouts come in bursts of 0.2 s on average
      max_range_m: 200.0             # source: the same data sheets (natural-target range up to ~150-300 m)
    relvel:
      fitted: false                  # at sea there is no payload-to-deck wire
      noise_mps: 0.0
  bench:
    mru:
      heave_noise_m: 0.05            # source: as realistic (the rig's platform is measured by the same MRU class)
      heave_noise_fraction: 0.05
      heave_error_omega_radps: 0.6
      heave_bias_m: 0.0
      attitude_noise_rad: 0.00035
      attitude_bias_rad: 0.0002
      rate_noise_radps: 0.0005
      latency_s: 0.005
      output_filter_tc_s: 0.005
    encoder:
      counts_per_rev: 65536
      speed_window_s: 0.02
    pressure:
      noise_pa: 1.0e+5
    range:
      fitted: true
      rate_hz: 50.0
      noise_m: 0.003
      dropout_share: 0.0             # indoors: no spray
      dropout_mean_s: 0.2
      max_range_m: 200.0
    relvel:
      fitted: true                   # source: paper section 5, the rig's wire sensor between payload and simulated deck
      noise_mps: 0.002               # assumption: a draw-wire encoder's speed, ~2 mm/s RMS
