# CRH3 half car (one rail): half of thesis Table 5.3 whole-vehicle values (SPEC 3).
defaults:
  - half_car_schema

type: half_car
mv: 20000.0    # car body mass (kg)
Jv: 2.735e5    # car body pitch inertia (kg m^2)
mb: 1600.0     # bogie mass (kg)
Jb: 3400.0     # bogie pitch inertia (kg m^2)
mw: 1200.0     # wheelset mass (kg)
kp: 1.04e6     # primary suspension stiffness per wheelset (N/m)
cp: 50.0e3     # primary damping (N s/m)
ks: 0.40e6     # secondary suspension stiffness per bogie (N/m)
cs: 60.0e3     # secondary damping (N s/m)
lw: 1.25       # half wheelbase (m)
lb: 8.6875     # half bogie-centre distance (m)
cars: 1              # cars in the train (SPEC 3.1), one behind the other
car_length: 24.175   # m, car centre to car centre (CRH3 intermediate car)
coupler_k: 0.0       # N/m, spring between adjacent car bodies' ends
coupler_c: 0.0       # N s/m, damper likewise
contact:
  law: hertz        # hertz | linear
  tread: conical    # conical | worn (Hertz constant G, SPEC 4)
  radius: 0.46      # wheel rolling radius (m)
  kc: 1.325e9       # N/m, linear law only (thesis Table 5.3)
