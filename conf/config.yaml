# tmem default study: CRH3 half car on CRTS II slab track (SPEC 8). SI units throughout.
defaults:
  - tmem_schema
  - track: crts2
  - vehicle: crh3
  - irregularity: chinese
  - solver: default
  - override hydra/job_logging: none   # no experiment.log: tmem prints what it has to say
  - _self_

speed_kmh: 200.0          # train speed (km/h), > 0
seed: 0                   # base seed: realisation i draws from (seed, i)
crn: true                 # common random numbers: realisation i has the same profile at every
                          # grid point of a sweep; false: each point its own stream
n_realisations: 512       # realisations of the study (its time on 2 cores: README, Quickstart)
first_realisation: 0      # the study runs realisations first_realisation .. + n_realisations - 1:
                          # a shard of a larger one (README, "Run one grid point on many nodes")
engine: batched           # batched (Taichi, many realisations at once) | reference (scipy oracle)
record: [0]               # realisations whose full time series are kept
frames: 400               # layer profiles of each recorded realisation over the window (the
                          # moving-element view; ~6 MB per 400 frames in recording.rrd), >= 0
sensitivity: null         # a Sobol sensitivity study (python -m tmem.sensitivity; conf/study/sobol.yaml)
rare_event: null          # P(metric beyond a threshold) by subset simulation (+study=rare_event)
uncertain: {}             # per-realisation laws of track supports and half-car values, e.g.
                          # +uncertain.track.subgrade.k.lognormal={median:65e6,cov:0.3}
                          # (uniform: [low, high]; normal: {mean, sd}; lognormal: {median, cov})

simulation:
  lead_in: 20.0           # m travelled before recording starts
  travel: 150.0           # m recorded after the lead-in
  ramp: 10.0              # m over which the irregularity ramps in (raised cosine)
  x_start: 0.0            # ground position (m) of r = 0 at t = 0

statistics:               # across realisations (SPEC 7); changing these never reruns a job
  confidence: 0.95        # of every interval
  bootstrap: 2000         # resamples of the bootstrap intervals
  unloading_limits: [0.6, 0.65, 0.8]   # fraction of realisations with unloading rate above
  return_periods: [10, 100, 1000]      # GEV return levels, in realisations

hydra:
  output_subdir: null     # no .hydra/: the run directory holds tmem's files only (config.yaml
                          # is the resolved config), and a refused run leaves none behind
  callbacks:
    sweep_summary:        # after a multirun: sweep table, report and recording of all jobs
      _target_: tmem.sweep.SweepSummary
