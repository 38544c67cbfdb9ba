"""Side-by-side ratios flatcrypt / OpenFHE, per SIMD class, from alternating runs.

usage: compare.py OPENFHE_PY FLATCRYPT [PAIRS [CLASSES [THREADS]]]
  e.g. compare.py "$OPENFHE_PY" target/release/flatcrypt 6 portable,avx2,avx512

Each round runs OpenFHE (openfhe_ckks.py 14 2) once, then `FLATCRYPT bench ckks
--log-n 14 --depth 2 --threads THREADS --json` (default one thread, as
OpenFHE's) once per class (FLATCRYPT_SIMD=class), so every
ratio compares runs seconds apart on the same machine state. Prints one JSON
object per class: the median ms of each side over the rounds, the median of
the per-round ratios and their range. Run with OMP_NUM_THREADS=1.
"""
import json
import os
import statistics
import subprocess
import sys

OPS = ["mul_relin_rescale", "rotate", "encrypt_pk", "decrypt"]
HERE = os.path.dirname(os.path.abspath(__file__))


def run_json(cmd, env=None):
    out = subprocess.run(cmd, check=True, capture_output=True, text=True,
                         env={**os.environ, **(env or {})}).stdout
    return json.loads(out.strip().splitlines()[-1])


def main():
    openfhe_py, flatcrypt = sys.argv[1], sys.argv[2]
    pairs = int(sys.argv[3]) if len(sys.argv) > 3 else 6
    classes = (sys.argv[4] if len(sys.argv) > 4 else "portable,avx2,avx512").split(",")
    threads = sys.argv[5] if len(sys.argv) > 5 else "1"
    peer, ours = [], {c: [] for c in classes}
    for _ in range(pairs):
        peer.append(run_json([openfhe_py, os.path.join(HERE, "openfhe_ckks.py"), "14", "2"]))
        for c in classes:
            ours[c].append(run_json([flatcrypt, "bench", "ckks", "--log-n", "14", "--depth", "2",
                                     "--threads", threads, "--json"], {"FLATCRYPT_SIMD": c}))
    for c in classes:
        row = {"simd": c, "threads": int(threads), "pairs": pairs}
        for op in OPS:
            ratios = [o[op] / p[op] for o, p in zip(ours[c], peer)]
            row[op] = {
                "flatcrypt_ms": round(statistics.median(o[op] for o in ours[c]), 3),
                "openfhe_ms": round(statistics.median(p[op] for p in peer), 3),
                "ratio": round(statistics.median(ratios), 3),
                "ratio_range": [round(min(ratios), 3), round(max(ratios), 3)],
            }
        print(json.dumps(row))


if __name__ == "__main__":
    main()
