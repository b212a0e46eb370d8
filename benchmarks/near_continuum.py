"""The measurement behind ``transpressor.ik.exact.NEAR_CONTINUUM``: where the exact solver's count
stops being the one at eps = 1e-4 along tilt and offset sweeps from the continuum family
(p_E = (0, 0, h), z_E = +-z1, h inside continuum_band), for 3 designs, against max|P|/bound.

Run: ``python benchmarks/near_continuum.py [rays per kind]`` (default 6; about a second once the kernels are compiled).
"""
import sys

import numpy as np

from transpressor import Transpressor
from transpressor.poses import pose_from_xyz_rpy
from transpressor.ik.continua import continuum_band
from transpressor.ik.exact import tangency_samples
from transpressor.ik.circle import N_SAMPLES
DESIGNS = [(3.0, 2.0, 0.5, 0.0), (2.5, 1.0, 0.4, 0.7), (1.2, 1.5, 0.8, -0.4)]
EPS = 10.0 ** -np.arange(4, 13.01, 0.5)
rng = np.random.default_rng(7)
worst_wrong = {}  # largest ratio with a wrong count, per design/kind
rows = []
for params in DESIGNS:
    r = Transpressor(*params)
    band = continuum_band(r)
    for kind in ("tilt", "offset"):
        for trial in range(int(sys.argv[1]) if len(sys.argv) > 1 else 6):
            lo, hi = band[rng.integers(len(band))]
            h = rng.uniform(lo + 0.05 * (hi - lo), hi - 0.05 * (hi - lo))
            yaw = rng.uniform(-3, 3); d = rng.normal(size=2); d /= np.linalg.norm(d)
            flip = rng.integers(2)  # z_E = -z1
            ref = None
            for eps in EPS:
                if kind == "tilt":
                    T = pose_from_xyz_rpy([0, 0, h], [eps * d[0] + np.pi * flip, eps * d[1], yaw])
                else:
                    T = pose_from_xyz_rpy([eps * d[0], eps * d[1], h], [np.pi * flip, 0, yaw])
                res = r.ik(T, method="exact")
                ratio = tangency_samples(np.ascontiguousarray(T), r.table, np.empty(N_SAMPLES), np.empty(N_SAMPLES))[2]
                n = -1 if res.infinite else len(res.q)
                if ref is None:
                    ref = n
                rows.append((params, kind, eps, ratio, n, ref, res.near_continuum))
                if n != ref and n != -1:
                    k = (params, kind)
                    worst_wrong[k] = max(worst_wrong.get(k, 0), ratio)
for k in sorted(worst_wrong, key=str):
    print("largest ratio with wrong count", k, f"{worst_wrong[k]:.2e}")

print("ref counts", sorted(set(x[5] for x in rows)))
# per design/kind: smallest eps with all right; summary by ratio decade
for params in DESIGNS:
    for kind in ("tilt", "offset"):
        sel = [x for x in rows if x[0] == params and x[1] == kind]
        wrong = [x for x in sel if x[4] != x[5] and x[4] != -1]
        right_lo = min((x[3] for x in sel if x[4] == x[5]), default=np.nan)
        flag_wrong = [x for x in wrong if not x[6]]
        print(params, kind, f"wrong {len(wrong)}/{len(sel)}, largest eps wrong {max((x[2] for x in wrong), default=0):.1e}, "
              f"largest ratio wrong {max((x[3] for x in wrong), default=0):.1e}, smallest ratio right {right_lo:.1e}, "
              f"wrong&unflagged {len(flag_wrong)}, flagged at eps>=1e-5: {sum(x[6] for x in sel if x[2] >= 1e-5)}")
for e in EPS:
    sel = [x for x in rows if x[2] == e]
    rat = [x[3] for x in sel]
    print(f"eps {e:.1e}: ratio {min(rat):.1e}..{max(rat):.1e}, wrong {sum(1 for x in sel if x[4] != x[5] and x[4] != -1)}, inf {sum(1 for x in sel if x[4] == -1)}, flagged {sum(x[6] for x in sel)}/{len(sel)}")
