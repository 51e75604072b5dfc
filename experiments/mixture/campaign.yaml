# The mixture importance sampler (rare_event.method=mixture) checked against plain Monte
# Carlo and subset simulation at 400 km/h, Gaussian amplitudes (README.md).
# python experiments/mixture/run.py (resumable), or python -m tmem.campaign experiments/mixture/campaign.yaml
common: [speed_kmh=400, irregularity.amplitudes=gaussian, "record=[]", frames=0]
points:
  # The short window (20 m recorded after the 20 m lead-in): mixture against plain passages.
  mx_short_045: [+study=rare_event, rare_event.method=mixture, simulation.travel=20,
                 rare_event.threshold=0.45, rare_event.samples=1000]
  mx_short_050: [+study=rare_event, rare_event.method=mixture, simulation.travel=20,
                 rare_event.threshold=0.5, rare_event.samples=1000]
  # The default window: P(> 0.65) and the threshold of about 1e-6.
  mx_065: [+study=rare_event, rare_event.method=mixture, rare_event.threshold=0.65]
  mx_070: [+study=rare_event, rare_event.method=mixture, rare_event.threshold=0.7]
  mc_short: [simulation.travel=20, n_realisations=20000]
  ss_070: [+study=rare_event, rare_event.threshold=0.7]
reports: true
