# CRTS II slab track, half track (one rail), thesis Table 5.4 / SPEC 8.
defaults:
  - track_schema

pads: discrete            # discrete | continuous (smeared to k/spacing, c/spacing per metre)
beam: timoshenko          # timoshenko | euler_bernoulli
boundary: fixed           # fixed | free (end nodes)

pad:                      # rail pad + fastening, per pad
  spacing: 0.625          # m
  k: 60.0e6               # N/m
  c: 50.0e3               # N s/m
mortar:                   # CA mortar, per metre of track
  k: 900.0e6              # N/m per m
  c: 80.0e3               # N s/m per m
  width: 1.275            # m, half slab width carrying it (mortar_stress_max)
subgrade:                 # per metre of track
  k: 65.0e6               # N/m per m
  c: 90.0e3               # N s/m per m
  width: 1.625            # m, half base bottom width carrying it (subgrade_stress_max)

rail:                     # CHN60
  rho: 7850.0
  E: 2.06e11
  nu: 0.3
  kappa: 0.4
  area: 7.745e-3          # m^2
  inertia: 3.217e-5       # m^4
slab:                     # half of 2.55 m x 0.20 m
  rho: 2500.0
  E: 3.9e10
  nu: 0.2
  kappa: 0.8333333333333334
  width_top: 1.275
  width_bottom: 1.275
  height: 0.20
base:                     # half of the 2.95 / 3.25 m trapezoid, 0.30 m high
  rho: 2500.0
  E: 3.3e10
  nu: 0.2
  kappa: 0.8333333333333334
  width_top: 1.475
  width_bottom: 1.625
  height: 0.30

mesh:                     # defaults from experiments/convergence
  grading: graded         # graded (fine only near the wheels) | uniform
  element_length: 0.0625  # m (pad spacing / 10); graded: within fine_zone of a wheel
  length: null            # m, domain centred on the train; null: the wheels' span + 2 margin
  margin: 20.0625         # m, beyond the outermost wheels when length is null (60 m for a car)
  fine_zone: 2.0          # m, graded: element_length up to this distance from a wheel
  growth: 1.2             # graded: ratio of neighbouring elements beyond it, in (1, 2]
  coarse_length: 0.625    # m, graded: longest element, <= track.pad.spacing
