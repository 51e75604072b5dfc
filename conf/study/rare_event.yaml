# @package _global_
# How often a passage exceeds a safety limit, down to 1e-6, by subset simulation (SPEC 9):
# python -m tmem.experiment +study=rare_event rare_event.threshold=0.6 speed_kmh=400
# or by importance sampling about the design points (Gaussian amplitudes, unloading rate):
# ... rare_event.method=mixture irregularity.amplitudes=gaussian
rare_event:
  method: subset          # subset (simulation) | mixture (importance sampling)
  metric: unloading_rate  # any per-realisation metric; failure above it (below for a *_min)
  threshold: 0.6          # the limit, in the metric's SI unit
  p0: 0.1                 # conditional probability of a level, in (0, 0.5]
  n_per_level: 1000       # N: evaluations per level (N p0 a whole number >= 2)
  max_levels: 8           # levels at most, level 0 included (p0^8 = 1e-8 at the defaults)
  compare: null           # run directory of a plain study of the scenario to draw over
  samples: 2000           # mixture: passages sampled (CoV about 0.1 per 400 on a linear tail)
record: []                # the recording holds the two realisations the study picks
