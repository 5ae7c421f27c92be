"""The paper's threat constraint (47)-(58) in NumPy, flown as a hawk safety method.

``proposed`` re-implements hawk's ``proposed`` threat layer: the adaptive velocity-obstacle CBF
(47) against the nearest threat, its Lie derivatives along the relative double integrator (50)
(with the corrected split of (51)), and the worst-case threat term as the printed (54) prices
it, rho * a_thr,max. It returns the constraint a.u + c >= 0; hawk's one pipeline solves it with
the peer constraint in its exact QP, as for every method. Its arithmetic is written in the same
order as hawk's Rust, so the two agree to the bit.

    python examples/python/numpy_cbf.py    # compares it with `proposed` and `none` on 20 seeds
"""

import math

import numpy as np


def _dot(a, b):
    # Left to right, as hawk's Rust sums a 3-vector dot product.
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _unit(v):
    n = math.sqrt(_dot(v, v))
    if math.isfinite(n) and n > 0.0:
        return v / n
    return np.zeros(3)


def proposed(inp):
    """The VO-CBF constraint of (48)/(54) against the nearest observed threat."""
    if inp.nearest is None:
        return None
    p = inp.params
    d, d_s, kappa, a_thr = p["d"], p["D_s_thr"], p["kappa"], p["a_thr_max"]
    threat = inp.threats[inp.nearest]
    p_r = threat[:3] - inp.pos
    v_r = threat[3:] - inp.vel
    r = math.sqrt(_dot(p_r, p_r))
    vn = math.sqrt(_dot(v_r, v_r))
    p_hat, v_hat = _unit(p_r), _unit(v_r)
    # (47): rho = D_s (r / D_s)^d, h = s |v_r| + p_r.v_r with s = sqrt(r^2 - rho^2).
    rho = d_s * (r / d_s) ** d if d_s > 0.0 else 0.0
    s2 = r * r - rho * rho
    pv = _dot(p_r, v_r)
    if not (math.isfinite(rho) and s2 > 0.0):
        # Inside the danger zone: s = 0, h = p_r.v_r (the limit from outside).
        h, dh_dp, dh_dv = pv, v_r, p_r
        rho = rho if math.isfinite(rho) else r
    else:
        s = math.sqrt(s2)
        ds_dr = (r - d * rho * rho / r) / max(s, 1e-9 * r)
        h = s * vn + pv
        dh_dp = p_hat * (vn * ds_dr) + v_r
        dh_dv = v_hat * s + p_r
    lf = _dot(dh_dp, v_r)
    worst = max(a_thr, 0.0) * rho
    return {"a": -dh_dv, "c": lf - worst + kappa * h, "h": h, "weight": 1.0}


if __name__ == "__main__":
    import hawkswarm

    hawkswarm.register("numpy-proposed", proposed, "the paper's VO-CBF in NumPy")
    campaign = hawkswarm.compare(
        "configs/paper-4.1.toml", methods=["proposed", "numpy-proposed", "none"], seeds=20
    )
    print(campaign.table[["method", "runs", "success_rate"]].to_string(index=False))
