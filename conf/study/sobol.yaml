# @package _global_
# Sobol sensitivity of the six track parameters over the thesis chapter 7 ranges (uniform),
# the design's samples run by python -m tmem.sensitivity (README, "Rank the track parameters").
sensitivity:
  parameters:             # config key: [low, high] (SI)
    track.pad.k: [20e6, 100e6]         # k1, N/m per pad
    track.pad.c: [20e3, 100e3]         # c1, N s/m per pad
    track.mortar.k: [500e6, 1300e6]    # k2, N/m^2
    track.mortar.c: [40e3, 120e3]      # c2, N s/m^2
    track.subgrade.k: [20e6, 100e6]    # k3, N/m^2
    track.subgrade.c: [50e3, 130e3]    # c3, N s/m^2
  outputs:                # metrics analysed: the mean of each over a sample's realisations
    - rail_displacement_max          # (wheel_load_reduction_rate: thesis Eq. 7.1 from the means)
    - contact_force_max
    - wheel_load_reduction_rate
  n_base: 64              # N, a power of two: N (D + 2) = 512 samples
  sample: 0               # the design row of a job (the command sweeps 0 .. N (D + 2) - 1)
  irregularity: false     # true: the profiles are a factor too, each realisation of a
                          # sample a replicate of the design (its own profile); false:
                          # common profiles, the indices those of a sample's mean
n_realisations: 16        # R: realisations per sample, the same profiles at every sample
solver:
  batch_size: 64          # lanes of an engine batch: 4 samples at one speed share one,
  lanes: 16               # each in a block of its own, which holds its model once
record: []                # no time series per sample
frames: 0
