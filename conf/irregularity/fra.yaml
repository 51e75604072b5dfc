# US FRA track classes 1-6 (Hamid & Yang 1981; coefficients as tabulated in Zhai,
# Vehicle-Track Coupled Dynamics, 2020, Table 2.2): S = k A Oc^2 / (O^2 (O^2 + Oc^2)),
# k = 0.25, Oc = 0.8245 rad/m. Valid for wavelengths 1.524-304.8 m.
defaults:
  - irregularity_schema
type: fra
component: vertical      # vertical | alignment
track_class: 6           # 1..6 (6 = best)
band: [2.0, 200.0]
dx: 0.125
method: ifft
rule: integral
amplitudes: fixed        # fixed | gaussian (SPEC 6)
