# P(unloading rate > 0.6) per km computed on a 1 km window, against the independence
# extrapolation from 20 m and 150 m windows: 400 km/h, Chinese mean, Gaussian amplitudes
# (README.md). python experiments/per_km/run.py (resumable)
common: [speed_kmh=400, irregularity.amplitudes=gaussian, "record=[]", frames=0,
         rare_event.threshold=0.6]
points:
  # The 1 km window (1,000 m recorded after the 20 m lead-in), subset simulation.
  km_subset: [+study=rare_event, simulation.travel=1000, rare_event.n_per_level=500,
              rare_event.max_levels=4]
  # The windows it is extrapolated from, by the mixture (experiments/mixture).
  m20_mixture: [+study=rare_event, rare_event.method=mixture, simulation.travel=20,
                rare_event.samples=1000]
  m150_mixture: [+study=rare_event, rare_event.method=mixture, rare_event.samples=1000]
reports: true
