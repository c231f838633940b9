"""Compiled outputs: the derivatives and derived quantities (spring torques, tire slips and
forces, engine torque, axle load, ...) at the output samples of a run, in the element modes
recorded there (:func:`drivetrain.simulation._kernels_rhs.evaluate` at every sample).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from drivetrain._numba_cache import install as _install_cache
from drivetrain.simulation._kernels import IP_M, IP_N, IP_NW
from drivetrain.simulation._kernels_rhs import evaluate, new_work

_install_cache()  # the cache locator of drivetrain's kernels, before the first @njit


@njit(cache=True)
def outputs(ts, ys, ip, fp, tt, tv, period, modes_out):
    """Derivatives and derived quantities at every output sample (in the modes recorded there).

    Returns ``dys (N, ny)``, ``tau (N, m)``, ``slip (N, nw)``, ``force (N, nw)``,
    ``extra (N, 5)`` (``[T_eng, axle_load, total_force, dv/dt, reaction of the driven node]``).
    """
    m = ip[IP_M]
    n = ip[IP_N]
    nw = ip[IP_NW]
    nt = ts.shape[0]
    ny = ys.shape[1]
    dys = np.empty((nt, ny))
    taus = np.empty((nt, m))
    slips = np.empty((nt, nw))
    forces = np.empty((nt, nw))
    extras = np.empty((nt, 5))
    dy = np.empty(ny)
    y = np.empty(ny)
    for k in range(nt):
        for i in range(ny):
            y[i] = ys[k, i]
        work = new_work(ip)
        evaluate(ts[k], y, dy, ip, fp, tt, tv, period, work, modes_out[k])
        for i in range(ny):
            dys[k, i] = dy[i]
        for i in range(m):
            taus[k, i] = work[i]
        for i in range(nw):
            slips[k, i] = work[m + n + i]
            forces[k, i] = work[m + n + nw + i]
        for i in range(4):
            extras[k, i] = work[m + n + 4 * nw + i]
        extras[k, 4] = work[m + n + 4 * nw + 6]
    return dys, taus, slips, forces, extras
