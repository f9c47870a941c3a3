#!/usr/bin/env python3
"""Times scipy.interpolate.griddata(method='linear') on a points file, as the Rust bench
survey_grid does with fluxmap's gridder: same points, same 0.125 m cells, I/O excluded.

usage: grid_vs_scipy.py POINTS.csv CELL_M [REPEATS]
prints: scipy_griddata_s=<best seconds> cells=<n> filled=<n>
"""
import subprocess
import sys
import time

try:
    import numpy as np
    from scipy.interpolate import griddata
except ImportError:
    subprocess.check_call([sys.executable, "-m", "pip", "install", "--quiet", "numpy", "scipy"])
    import numpy as np
    from scipy.interpolate import griddata


def main():
    path, cell = sys.argv[1], float(sys.argv[2])
    repeats = int(sys.argv[3]) if len(sys.argv) > 3 else 3
    pts = np.loadtxt(path, delimiter=",", skiprows=1)
    x, y, v = pts[:, 0], pts[:, 1], pts[:, 2]
    # The same lattice fluxmap uses: origin snapped up to a multiple of the cell.
    x0 = np.ceil(x.min() / cell) * cell
    y0 = np.ceil(y.min() / cell) * cell
    nx = int(np.floor((x.max() - x0) / cell)) + 1
    ny = int(np.floor((y.max() - y0) / cell)) + 1
    gx, gy = np.meshgrid(x0 + cell * np.arange(nx), y0 + cell * np.arange(ny))
    best = float("inf")
    out = None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = griddata((x, y), v, (gx, gy), method="linear")
        best = min(best, time.perf_counter() - t0)
    print(f"scipy_griddata_s={best:.4f} cells={nx * ny} filled={int(np.isfinite(out).sum())}")


if __name__ == "__main__":
    main()
