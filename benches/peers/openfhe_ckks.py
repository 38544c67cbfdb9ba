"""Median ms of OpenFHE's CKKS operations at flatcrypt's benchmark shape, as JSON.

usage: openfhe_ckks.py [LOG_N [DEPTH [REPS]]]   (defaults 14 2 30)

Ring 2^LOG_N, a 60-bit first prime, DEPTH 40-bit scaling primes, one
key-switching digit (OpenFHE then picks the special primes), scale 2^40,
manual rescaling, single thread when OMP_NUM_THREADS=1; the operations
and inputs of `flatcrypt bench ckks` (rotate: one slot).
"""
import json
import statistics
import sys
import time

import openfhe as fhe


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
    params = fhe.CCParamsCKKSRNS()
    params.SetRingDim(1 << log_n)
    params.SetBatchSize(1 << (log_n - 1))
    params.SetMultiplicativeDepth(depth)
    params.SetFirstModSize(60)
    params.SetScalingModSize(40)
    params.SetNumLargeDigits(1)
    params.SetScalingTechnique(fhe.FIXEDMANUAL)
    params.SetSecurityLevel(fhe.HEStd_NotSet)  # the ring is fixed here
    cc = fhe.GenCryptoContext(params)
    for feature in (fhe.PKESchemeFeature.PKE, fhe.PKESchemeFeature.KEYSWITCH,
                    fhe.PKESchemeFeature.LEVELEDSHE):
        cc.Enable(feature)
    keys = cc.KeyGen()
    cc.EvalMultKeyGen(keys.secretKey)
    cc.EvalRotateKeyGen(keys.secretKey, [1])
    slots = 1 << (log_n - 1)
    values = [((i % 17) - 8) / 8 for i in range(slots)]
    pt = cc.MakeCKKSPackedPlaintext(values)
    ct = cc.Encrypt(keys.publicKey, pt)
    ops = {
        "encrypt_pk": lambda: cc.Encrypt(keys.publicKey, pt),
        "decrypt": lambda: cc.Decrypt(keys.secretKey, ct),
        "mul_relin_rescale": lambda: cc.Rescale(cc.EvalMult(ct, ct)),
        "rotate": lambda: cc.EvalRotate(ct, 1),
    }
    row = {name: median_ms(op, reps) for name, op in ops.items()}
    row.update(peer="openfhe", log_n=log_n, depth=depth)
    print(json.dumps(row))


if __name__ == "__main__":
    main()
