"""count_fast == count_brute at 100^4 on the bench's states (brute counts cached in a JSON file).

``python scripts/verify_brute.py [N_STATES] [MODELS...]``; the brute-force counts are stored in
``/tmp/mm_fac_brute_counts.json`` (they do not depend on the kernel), the fast ones recomputed.
"""
import json
import pathlib
import sys
import time

from mm_fac import fac
from mm_fac.bench import _states
from mm_fac.fac import AccelerationGrid
from mm_fac.robot import load_robot
from mm_fac.stability import stability_map
from mm_fac.terrain import Sinusoid

CACHE = pathlib.Path("/tmp/mm_fac_brute_counts.json")
n = int(sys.argv[1]) if len(sys.argv) > 1 else 20
models = sys.argv[2:] or ["cwc"]
arm = load_robot("paper")
terrain = Sinusoid(0.3, 0.5, 0.3, 0.5)
grid = AccelerationGrid.with_arm()
known = json.loads(CACHE.read_text()) if CACHE.exists() else {}
bad = 0
for model in models:
    for i, state in enumerate(_states(20, 0)[:n]):
        smap = stability_map(arm, terrain, state, model)
        key = f"{model}:{i}:{smap.G.tobytes().hex()[:32]}:{smap.h.tobytes().hex()[:32]}"
        if key not in known:
            t0 = time.perf_counter()
            known[key] = fac.count_brute(smap.G, smap.h, grid)
            CACHE.write_text(json.dumps(known))
            print(f"  brute {model} {i}: {time.perf_counter() - t0:.1f} s", flush=True)
        fast = fac.count_fast(smap.G, smap.h, grid)
        same = fast == known[key]
        bad += not same
        print(model, i, smap.G.shape[0], "rows", fast, known[key], "OK" if same else "MISMATCH",
              flush=True)
print("mismatches:", bad)
