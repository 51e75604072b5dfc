# German high-speed spectrum, high interference (Xia, Zhang & Guo 2018, via thesis Table 6.1;
# SPEC 6 corrects its typos). The formula has no published band: tmem accepts 1-300 m and
# uses the Chinese band 2-200 m by default, as the thesis does when comparing them.
defaults:
  - irregularity_schema
type: german_high
component: vertical      # vertical | alignment | cross_level | gauge
band: [2.0, 200.0]       # [lambda_min, lambda_max] m
dx: 0.125
method: ifft
rule: integral
amplitudes: fixed        # fixed | gaussian (SPEC 6)
