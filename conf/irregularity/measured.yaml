# A measured profile from a CSV with header 'x,z' (m, x increasing): used as it is,
# linearly interpolated, the same for every realisation.
defaults:
  - irregularity_schema
type: measured
path: ???                # irregularity.path=/path/to/profile.csv
dx: 0.125                # m, spacing the engines resample it at
