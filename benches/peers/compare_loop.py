"""Side-by-side ratios of the encrypted loop, flatcrypt / TenSEAL, per SIMD class.

usage: compare_loop.py TENSEAL_PY FLATCRYPT [ROUNDS [CLASSES [STEPS]]]
  e.g. compare_loop.py "$TENSEAL_PY" target/release/flatcrypt 6 avx2,portable 100

Each round runs tenseal_loop.py in both layouts (per-value: the paper's, one
ciphertext per scalar; packed: one ciphertext each way) for STEPS samples
(default 100), then, once per class (FLATCRYPT_SIMD=class), `FLATCRYPT bench
loop --steps STEPS --threads 1 --json` in the default layout (regions: one
ciphertext each way) and with `--packing per-value`, so every ratio compares
runs seconds apart. Prints one JSON object per class: the median p50 ms of
each run over the rounds and the median (range) of the per-round ratios of
p50s. Run with OMP_NUM_THREADS=1.
"""
import json
import os
import statistics
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
# (flatcrypt packing, TenSEAL layout) pairs compared; the first is the target.
PAIRS = [("regions", "per-value"), ("regions", "packed"), ("per-value", "per-value")]


def p50(cmd, env=None):
    out = subprocess.run(cmd, check=True, capture_output=True, text=True,
                         env={**os.environ, **(env or {})}).stdout
    return json.loads(out.strip().splitlines()[-1])["p50_ms"]


def main():
    tenseal_py, flatcrypt = sys.argv[1], sys.argv[2]
    rounds = int(sys.argv[3]) if len(sys.argv) > 3 else 6
    classes = (sys.argv[4] if len(sys.argv) > 4 else "portable,avx2").split(",")
    steps = sys.argv[5] if len(sys.argv) > 5 else "100"
    peer = {lay: [] for lay in ("per-value", "packed")}
    ours = {(c, p): [] for c in classes for p in ("regions", "per-value")}
    for _ in range(rounds):
        for lay in peer:
            peer[lay].append(p50([tenseal_py, os.path.join(HERE, "tenseal_loop.py"), steps, lay]))
        for c in classes:
            for p in ("regions", "per-value"):
                ours[(c, p)].append(p50([flatcrypt, "bench", "loop", "--steps", steps,
                                         "--threads", "1", "--packing", p, "--json"],
                                        {"FLATCRYPT_SIMD": c}))
    for c in classes:
        row = {"simd": c, "rounds": rounds, "steps": int(steps)}
        for mine, theirs in PAIRS:
            ratios = [o / t for o, t in zip(ours[(c, mine)], peer[theirs])]
            row[f"flatcrypt_{mine}/tenseal_{theirs}"] = {
                "flatcrypt_ms": round(statistics.median(ours[(c, mine)]), 3),
                "tenseal_ms": round(statistics.median(peer[theirs]), 3),
                "ratio": round(statistics.median(ratios), 4),
                "ratio_range": [round(min(ratios), 4), round(max(ratios), 4)],
                "speedup": round(1 / statistics.median(ratios), 1),
            }
        print(json.dumps(row))


if __name__ == "__main__":
    main()
