"""The Newton stopping rule of the contact forces, shared by every solver."""


def newton_change(dF, F_new):
    """Relative change of the wheel forces in one Newton iteration (-):
    ``max_j |dF_j| / max(max_j |F_j|, 1 N)``; iterations stop below ``solver.newton_tol``.

    Plain arithmetic on numpy arrays or Taichi vectors: the batched engine compiles this
    same function into its kernel (``ti.func``).
    """
    return abs(dF).max() / max(abs(F_new).max(), 1.0)
