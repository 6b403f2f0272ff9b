"""Median 4-D count time per contact model (paper, lateral, cwc) on the bench's 20 states."""
import statistics
import sys
import time

from mm_fac import fac
from mm_fac.bench import _states
from mm_fac.fac import AccelerationGrid
from mm_fac.robot import load_robot
from mm_fac.stability import stability_map
from mm_fac.terrain import Sinusoid

arm = load_robot("paper")
t = Sinusoid(0.3, 0.5, 0.3, 0.5)
g4 = AccelerationGrid.with_arm()
sts = _states(20, 0)
reps = int(sys.argv[1]) if len(sys.argv) > 1 else 1
for model in ["paper", "lateral", "cwc"]:
    ts = []
    cs = []
    maps = [stability_map(arm, t, s, model) for s in sts]
    for m in maps:
        fac.count(m.G, m.h, g4)
        best = float("inf")
        for _ in range(reps):
            t0 = time.perf_counter()
            c = fac.count(m.G, m.h, g4)
            best = min(best, time.perf_counter() - t0)
        ts.append(best)
        cs.append(c)
    print(model, f"rows {maps[0].G.shape[0]} median {1e3 * statistics.median(ts):.2f} ms "
          f"max {1e3 * max(ts):.2f}", cs[:6], sum(cs))
