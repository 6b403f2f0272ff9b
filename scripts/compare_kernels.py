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
from mm_fac.robot import load_base, load_robot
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

terrain = Sinusoid(0.3, 0.5, 0.3, 0.5)
col = fac.np.zeros(1, dtype=fac.np.int32)


def timed(kernel, G, h, grid):  # noqa: N803
    """Best of ``repeat`` wall times [s] of one count (after a warm-up) and the count."""
    packed, npts = grid._packed_axes
    kernel(G, h, packed, npts, col, col, False)
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        c = kernel(G, h, packed, npts, col, col, False)
        best = min(best, time.perf_counter() - t0)
    return best, c


states = _states(20, 0)
for label, robot, grid in [("4D 100^4", load_robot("paper"), AccelerationGrid.with_arm()),
                           ("2D 100^2", load_base(), AccelerationGrid.base())]:
    print(f"{label} count, 20 bench states, best of {repeat}; old = {commit}")
    for model in ["paper", "lateral", "cwc"]:
        t_old, t_new = [], []
        for state in states:
            if robot.n_arm == 0:
                state = state.replace(arm_angles=fac.np.zeros(0), arm_rates=fac.np.zeros(0))
            smap = stability_map(robot, terrain, state, model)
            G, h = fac._check(smap.G, smap.h, grid)  # noqa: N806
            a, ca = timed(old.count_kernel, G, h, grid)
            b, cb = timed(_count_kernels.count_kernel, G, h, grid)
            assert ca == cb, (model, ca, cb)
            t_old.append(a)
            t_new.append(b)
        unit, scale = ("ms", 1e3) if robot.n_arm else ("us", 1e6)
        print(f"  {model:8s} rows {smap.G.shape[0]:3d}  old median "
              f"{scale * statistics.median(t_old):6.2f} {unit} (max {scale * max(t_old):6.2f})  "
              f"new median {scale * statistics.median(t_new):6.2f} {unit} "
              f"(max {scale * max(t_new):6.2f})")
