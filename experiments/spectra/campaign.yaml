# Spectra (README.md): the default study (CRH3 on CRTS II at 200 km/h, 150 m after a 20 m
# lead-in) under every spectrum, with fixed (the thesis's) and Gaussian amplitudes, and a
# smooth rail. python experiments/spectra/run.py runs it and writes the tables.
common: [n_realisations=1000, "record=[]", frames=0]
reports: false            # the analysis reads the points' summaries: no report per point
points:
  german_low_fixed: [irregularity=german_low, irregularity.amplitudes=fixed]
  german_high_fixed: [irregularity=german_high, irregularity.amplitudes=fixed]
  chinese_10_fixed: [irregularity=chinese, irregularity.percentile=10, irregularity.amplitudes=fixed]
  chinese_25_fixed: [irregularity=chinese, irregularity.percentile=25, irregularity.amplitudes=fixed]
  chinese_50_fixed: [irregularity=chinese, irregularity.percentile=50, irregularity.amplitudes=fixed]
  chinese_63.2_fixed: [irregularity=chinese, irregularity.percentile=63.2, irregularity.amplitudes=fixed]
  chinese_75_fixed: [irregularity=chinese, irregularity.percentile=75, irregularity.amplitudes=fixed]
  chinese_90_fixed: [irregularity=chinese, irregularity.percentile=90, irregularity.amplitudes=fixed]
  fra_4_fixed: [irregularity=fra, irregularity.track_class=4, irregularity.amplitudes=fixed]
  fra_5_fixed: [irregularity=fra, irregularity.track_class=5, irregularity.amplitudes=fixed]
  fra_6_fixed: [irregularity=fra, irregularity.track_class=6, irregularity.amplitudes=fixed]
  german_low_gaussian: [irregularity=german_low, irregularity.amplitudes=gaussian]
  german_high_gaussian: [irregularity=german_high, irregularity.amplitudes=gaussian]
  chinese_10_gaussian: [irregularity=chinese, irregularity.percentile=10, irregularity.amplitudes=gaussian]
  chinese_25_gaussian: [irregularity=chinese, irregularity.percentile=25, irregularity.amplitudes=gaussian]
  chinese_50_gaussian: [irregularity=chinese, irregularity.percentile=50, irregularity.amplitudes=gaussian]
  chinese_63.2_gaussian: [irregularity=chinese, irregularity.percentile=63.2, irregularity.amplitudes=gaussian]
  chinese_75_gaussian: [irregularity=chinese, irregularity.percentile=75, irregularity.amplitudes=gaussian]
  chinese_90_gaussian: [irregularity=chinese, irregularity.percentile=90, irregularity.amplitudes=gaussian]
  fra_4_gaussian: [irregularity=fra, irregularity.track_class=4, irregularity.amplitudes=gaussian]
  fra_5_gaussian: [irregularity=fra, irregularity.track_class=5, irregularity.amplitudes=gaussian]
  fra_6_gaussian: [irregularity=fra, irregularity.track_class=6, irregularity.amplitudes=gaussian]
  smooth: [irregularity=none, n_realisations=2]  # its realisations all alike
