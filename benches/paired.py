"""Two flatcrypt builds (or settings) side by side: alternating runs, median ratios.

usage: paired.py PAIRS A B -- ARGS...
  e.g. paired.py 8 /tmp/flatcrypt-old target/release/flatcrypt -- bench ckks --threads 1 --json
       paired.py 6 "env FLATCRYPT_SIMD=portable target/release/flatcrypt" target/release/flatcrypt -- bench loop --json

A and B are commands (split on spaces); each pair runs `A ARGS` then `B
ARGS` (the order swapped every other pair), each printing one JSON object
on its last line. Prints, for every numeric key the two share, the median of
each side and the median (range) of the per-pair ratios B / A.
"""
import json
import statistics
import subprocess
import sys


def run(cmd):
    out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def main():
    if "--" not in sys.argv:
        sys.exit(__doc__)
    at = sys.argv.index("--")
    pairs, a, b = int(sys.argv[1]), sys.argv[2].split(), sys.argv[3].split()
    args = sys.argv[at + 1:]
    ra, rb = [], []
    for i in range(pairs):
        if i % 2 == 0:
            ra.append(run(a + args))
            rb.append(run(b + args))
        else:
            rb.append(run(b + args))
            ra.append(run(a + args))
    keys = [k for k, v in ra[0].items()
            if isinstance(v, (int, float)) and not isinstance(v, bool) and k in rb[0]]
    for k in keys:
        xs, ys = [r[k] for r in ra], [r[k] for r in rb]
        if not all(xs):
            continue
        ratios = [y / x for x, y in zip(xs, ys)]
        print(json.dumps({"key": k, "a": round(statistics.median(xs), 4),
                          "b": round(statistics.median(ys), 4),
                          "b/a": round(statistics.median(ratios), 4),
                          "range": [round(min(ratios), 4), round(max(ratios), 4)]}))


if __name__ == "__main__":
    main()
