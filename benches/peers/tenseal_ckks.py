"""Median ms of TenSEAL's (Microsoft SEAL's) CKKS operations, as JSON.

usage: tenseal_ckks.py [LOG_N [DEPTH [REPS]]]   (defaults 14 2 30)

Moduli 60, DEPTH × 40, 60 bits (the last one special), scale 2^40, one
thread. TenSEAL's product relinearizes and rescales; its vectors have no
one-step rotation of a whole ciphertext, so rotate is left out.
"""
import json
import statistics
import sys
import time

import tenseal as ts


def median_ms(op, reps):
    op()  # warm-up
    times = []
    for _ in range(reps):
        start = time.perf_counter()
        op()
        times.append(time.perf_counter() - start)
    return 1e3 * statistics.median(times)


def main():
    args = [int(a) for a in sys.argv[1:]]
    log_n, depth, reps = (args + [14, 2, 30][len(args):])[:3]
    ctx = ts.context(ts.SCHEME_TYPE.CKKS, poly_modulus_degree=1 << log_n,
                     coeff_mod_bit_sizes=[60] + [40] * depth + [60], n_threads=1)
    ctx.global_scale = 2 ** 40
    ctx.generate_relin_keys()
    slots = 1 << (log_n - 1)
    values = [((i % 17) - 8) / 8 for i in range(slots)]
    ct = ts.ckks_vector(ctx, values)
    ops = {
        "encrypt_pk": lambda: ts.ckks_vector(ctx, values),
        "decrypt": lambda: ct.decrypt(),
        "mul_relin_rescale": lambda: ct * ct,
    }
    row = {name: median_ms(op, reps) for name, op in ops.items()}
    row.update(peer="tenseal", log_n=log_n, depth=depth)
    print(json.dumps(row))


if __name__ == "__main__":
    main()
