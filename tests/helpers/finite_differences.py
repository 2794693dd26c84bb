"""Central finite differences shared by the derivative tests."""

import numpy as np


def central_fd(fun, z, rel=1e-6):
    """d fun / d z by central differences, step `rel * max(1, |z_i|)`; columns last."""
    cols = []
    for i in range(z.shape[0]):
        dz = rel * max(1.0, abs(z[i]))
        e = np.zeros_like(z)
        e[i] = dz
        cols.append((fun(z + e) - fun(z - e)) / (2 * dz))
    return np.stack(cols, axis=-1)
