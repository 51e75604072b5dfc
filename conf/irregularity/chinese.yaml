# Chinese ballastless high-speed track spectrum, TB/T 3352-2014 (thesis Tables 6.2-6.4).
defaults:
  - irregularity_schema
type: chinese
component: vertical      # vertical | alignment | cross_level | gauge
percentile: 63.2         # %, in (0, 100): factor -ln(1 - p); 63.2 labels the mean (factor 1)
band: [2.0, 200.0]       # [lambda_min, lambda_max] m: the standard's valid range
dx: 0.125                # m, sample spacing, <= lambda_min / 8
method: ifft             # ifft | trig (trigonometric series)
rule: integral           # integral (bin integral, default) | point (Chen & Zhai, the thesis)
amplitudes: fixed        # fixed (every realisation the same bin amplitudes: the thesis)
                         # | gaussian (random cosine and sine coefficients: SPEC 6)
