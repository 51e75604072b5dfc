defaults:
  - solver_schema

dt_max: 2.0e-4        # s, longest step; dt = T_p / max(ceil(T_p / dt_max), steps_per_pad)
steps_per_pad: 57     # fewest steps per pad period T_p = Ls / V (57 at 200 km/h by dt_max)
newton_tol: 1.0e-8    # max |dF| / max(max |F|, 1 N)
newton_max_iter: 50
# batched engine (engine=batched)
batch_size: 64        # realisations integrated together (memory ~ batch x 4 x DOFs x 8 bytes)
lanes: 16             # realisations per vector block (vectorised across realisations)
threads: 0            # CPU threads for the blocks; 0 = all cores
arch: cpu             # cpu | cuda | vulkan (where Taichi finds the device)
precision: f64        # f64 | f32 (state and matrices; factorisation always in f64)
diagonals: per_dof_type  # per_dof_type | shared: each DOF type's own band diagonals
                         # compiled in (steps 1.2-1.3x faster, same bits, compile 2.5-4x
                         # longer, once: Taichi's disk cache) or the diagonals any row uses
