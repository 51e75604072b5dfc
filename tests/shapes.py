"""The tests' few engine shapes, shared by every module.

An engine's kernels are compiled for its shape (mesh, plan, blocks of lanes, recorded
realisations and frames, diagonals, thread count) and kept in Taichi's disk cache, which
serves any later engine of that shape, in any process (tmem.solve.runtime.init_taichi).
So the tests whose subject is not the shape build one of these, and the suite compiles
each once.
"""

#: A short run: 1 m lead-in and 2 m recorded, about five pad periods.
SHORT = ["simulation.lead_in=1", "simulation.travel=2", "simulation.ramp=0.5"]
#: Small blocks compile fast; the arithmetic per lane is the same for any width.
LANES = 4
#: Layer profiles kept per recorded realisation.
FRAMES = 7
#: A study of that shape in the default diagonals (per DOF type) ...
STUDY = [*SHORT, f"solver.lanes={LANES}", f"solver.batch_size={LANES}", f"frames={FRAMES}"]
#: ... and in the shared ones: they compile in half the time and give the same bits
#: (tests/test_batched.py::test_per_dof_type_diagonals_give_the_same_bits).
TINY = [*STUDY, "solver.diagonals=shared"]
