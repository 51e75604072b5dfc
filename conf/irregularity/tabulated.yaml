# A user PSD from a CSV with header 'f,S' (f in 1/m increasing, S in m^2/(1/m) > 0),
# interpolated log-log; valid between its first and last f.
defaults:
  - irregularity_schema
type: tabulated
path: ???                # irregularity.path=/path/to/psd.csv
component: vertical
band: [2.0, 200.0]
dx: 0.125
method: ifft
rule: integral
amplitudes: fixed        # fixed | gaussian (SPEC 6)
