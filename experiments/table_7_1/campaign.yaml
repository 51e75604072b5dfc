# Thesis Table 7.1 reconciled (README.md): the default study and one candidate choice of
# the thesis at a time, each with the same 256 realisations (common random numbers).
# python -m tmem.campaign experiments/table_7_1/campaign.yaml, or python experiments/table_7_1/run.py
common: [n_realisations=256, "record=[]", frames=0]
points:
  default: []                                # tmem's default: integral rule, band 2-200 m, 150 m
  point_rule: [irregularity.rule=point]      # the thesis's amplitude rule, S(f_k) df
  band_3: ["irregularity.band=[3,200]"]      # no waves shorter than 3 m
  band_4: ["irregularity.band=[4,200]"]
  band_5: ["irregularity.band=[5,200]"]
  window_50: [simulation.travel=50]          # the extremes over 50 m instead of 150 m
  percentile_31: [irregularity.percentile=31]  # the amplitude x0.61 (variance -ln(0.69))
