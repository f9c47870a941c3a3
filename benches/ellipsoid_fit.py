"""Baseline for benches/calib.rs: pandas read_csv + a numpy least-squares ellipsoid fit
(the study's algebraic "RMS" method, Petrov's formulation) of the same file fluxmap reads."""
import sys
import time

import numpy as np
import pandas as pd

path = sys.argv[1]
t0 = time.perf_counter()
df = pd.read_csv(path)
x, y, z = (df[c].to_numpy(dtype=np.float64) for c in ("x", "y", "z"))
# Centre and scale as fluxmap does, so the comparison is of equal numerical care.
c = np.array([x.mean(), y.mean(), z.mean()])
s = np.sqrt(((x - c[0]) ** 2 + (y - c[1]) ** 2 + (z - c[2]) ** 2).mean())
u, v, w = (x - c[0]) / s, (y - c[1]) / s, (z - c[2]) / s
D = np.column_stack([u * u, v * v, w * w, 2 * u * v, 2 * u * w, 2 * v * w, 2 * u, 2 * v, 2 * w])
p, *_ = np.linalg.lstsq(D, np.ones_like(u), rcond=None)
A = np.array([[p[0], p[3], p[4]], [p[3], p[1], p[5]], [p[4], p[5], p[2]]])
centre = -np.linalg.solve(A, p[6:9])
k = 1.0 + centre @ A @ centre
evals, evecs = np.linalg.eigh(A / k)
M = evecs @ np.diag(np.sqrt(evals)) @ evecs.T / s
b = c + s * centre
corrected = (np.column_stack([x, y, z]) - b) @ M.T
total = np.linalg.norm(corrected, axis=1)
elapsed = time.perf_counter() - t0
print(f"{elapsed:.4f} {total.std() / total.mean():.3e}")
