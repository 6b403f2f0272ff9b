"""Old (a given commit's) vs current count kernel, side by side in one process, per model.

``python scripts/compare_kernels.py [COMMIT] [REPEAT]``: the old ``_count_kernels.py`` is
written to a temporary folder and imported from there; both kernels get the same arrays.
"""
import importlib
import pathlib
import statistics
import subprocess
import sys
import tempfile
import time

from mm_fac import _count_kernels, fac
from mm_fac.bench import _states
from mm_fac.fac import AccelerationGrid
from mm_fac.robot import load_robot
from mm_fac.stability import stability_map
from mm_fac.terrain import Sinusoid

commit = sys.argv[1] if len(sys.argv) > 1 else "0c78292"
repeat = int(sys.argv[2]) if len(sys.argv) > 2 else 3
folder = pathlib.Path(tempfile.gettempdir()) / f"mm_fac_old_kernel_{commit}"
folder.mkdir(exist_ok=True)
path = folder / "old_count_kernels.py"
source = subprocess.run(["git", "show", f"{commit}:mm_fac/_count_kernels.py"], check=True,
                        capture_output=True, text=True).stdout
if not path.exists() or path.read_text() != source:
    path.write_text(source)
sys.path.insert(0, str(folder))
old = importlib.import_module("old_count_kernels")

arm = load_robot("paper")
terrain = Sinusoid(0.3, 0.5, 0.3, 0.5)
grid = AccelerationGrid.with_arm()
packed, npts = grid._packed_axes
col = fac.np.zeros(1, dtype=fac.np.int32)


def timed(kernel, G, h):  # noqa: N803
    """Best of ``repeat`` wall times [s] of one count (after a warm-up) and the count."""
    kernel(G, h, packed, npts, col, col, False)
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        c = kernel(G, h, packed, npts, col, col, False)
        best = min(best, time.perf_counter() - t0)
    return best, c


print(f"4D 100^4 count, 20 bench states, best of {repeat}; old = {commit}")
for model in ["paper", "lateral", "cwc"]:
    t_old, t_new = [], []
    for state in _states(20, 0):
        smap = stability_map(arm, terrain, state, model)
        G, h = fac._check(smap.G, smap.h, grid)  # noqa: N806
        a, ca = timed(old.count_kernel, G, h)
        b, cb = timed(_count_kernels.count_kernel, G, h)
        assert ca == cb, (model, ca, cb)
        t_old.append(a)
        t_new.append(b)
    print(f"{model:8s} rows {smap.G.shape[0]:3d}  old median {1e3 * statistics.median(t_old):6.2f}"
          f" ms (max {1e3 * max(t_old):6.2f})  new median {1e3 * statistics.median(t_new):6.2f}"
          f" ms (max {1e3 * max(t_new):6.2f})")
