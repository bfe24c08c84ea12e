"""First-call cost: ``gym.make`` + ``reset`` + one controller episode, for a cold numba cache.

    d=$(mktemp -d); NUMBA_CACHE_DIR=$d GEAR_AVC_CACHE=$d python benchmarks/cold_compile.py [CONTROLLER]

With a fresh ``NUMBA_CACHE_DIR`` every kernel compiles (what a user's first call pays); the
controller (default ``vsmfxlms``, standard preset at 0.52) identifies its secondary path first
(``GEAR_AVC_CACHE`` empty: no cached identification) and runs a 2000-sample episode.
"""

import sys
import time

t0 = time.perf_counter()
import gymnasium as gym  # noqa: E402

import controllers  # noqa: E402
import gear_env  # noqa: E402, F401

env = gym.make("GearVibration-v0", excitation_frequency=0.52)
env.reset(seed=0)
t1 = time.perf_counter()
ctrl = controllers.make(sys.argv[1] if len(sys.argv) > 1 else "vsmfxlms", env=env, preset="standard")
rec = controllers.run_episode(ctrl, env, 2000, seed=0)
t2 = time.perf_counter()
print(f"make+reset {t1 - t0:.2f} s; controller make+episode {t2 - t1:.2f} s; total {t2 - t0:.2f} s")
