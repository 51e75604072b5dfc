# Constant moving forces, no vehicle dynamics (validation against analytical solutions).
defaults:
  - moving_load_schema

type: moving_load
positions: [0.0]      # m, moving frame (r)
forces: [68670.0]     # N, downward positive
