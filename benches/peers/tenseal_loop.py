"""The sampled unicycle loop of `flatcrypt bench loop`, with the cloud on TenSEAL.

usage: tenseal_loop.py [STEPS [LAYOUT [LOG_N]]]   (defaults 50 per-value 14)

The experiment is flatcrypt's default loop (docs/reproduction.md): the
unicycle with a dynamic extension on v from (x, y, θ, v) = (0.5, 3.5, π/6, 1),
the unit circle z = (sin t, −cos t) as reference, T = 10 ms, feedback poles
(−1, −3) and observer poles (−4, −6) on each of the two Brunovsky chains
(K = (3, 4), L = (10, 24)), the measured observer start
ẑ(0) = (x(0), 0, y(0), 0), one explicit Euler observer step per sample on the
cloud, the input map a = cos θ̂ v₁ + sin θ̂ v₂, ω = (cos θ̂ v₂ − sin θ̂ v₁)/v
with θ̂ from ẑ and v from the plant. The gains are encrypted once at setup.

What one sample times is what `bench loop` times: the plant's features and
encryption, the cloud, the plant's decryption and decoding, on one thread;
the reference of the sample is encrypted before the timer starts (it is
known in advance), and the plant's integration between samples (RK4, ten
substeps, input held) runs after it.

LAYOUT (both use Δ = 2^40, scaling primes of 40 bits, one thread):
  per-value  the paper's: one ciphertext per scalar (y, ẑ, the four features
             cos θ̂, sin θ̂, cos θ̂/v, sin θ̂/v up; ẑ⁺, a, ω down), gains K,
             T·K, T·L encrypted, depth 2, moduli 60, 40, 40, 60 bits.
  packed     one ciphertext each way, as flatcrypt's default (regions)
             layout: the plant sends, for every output, each chain's inputs
             (ẑ, y, z_ref, v_ref) multiplied by the feature that output needs,
             in one vector; the cloud multiplies it lane by lane with the
             encrypted coefficients of the sample's linear map (one product,
             relinearized and rescaled); the plant adds each output's lanes.
             Depth 1, moduli 60, 40, 60 bits.

Prints one JSON object: median (p50) and p99 ms per sample and the largest
|encrypted − clear| of x, y, θ, v over the run (the same loop in floats).
"""
import json
import math
import statistics
import sys
import time

import tenseal as ts

PERIOD = 0.01
K = (3.0, 4.0)  # feedback poles -1, -3: s^2 + 4 s + 3
L = (10.0, 24.0)  # observer poles -4, -6: s^2 + 10 s + 24
X0 = (0.5, 3.5, math.pi / 6, 1.0)


def reference(t):
    """Per chain: (z_ref, ż_ref) and v_ref = z̈_ref of the unit circle."""
    s, c = math.sin(t), math.cos(t)
    return [((s, c), -s), ((-c, s), c)]


def features(z_hat, v):
    """cos θ̂, sin θ̂, cos θ̂ / v, sin θ̂ / v, θ̂ from the estimated velocities."""
    th = math.atan2(z_hat[1][1], z_hat[0][1])
    c, s = math.cos(th), math.sin(th)
    return c, s, c / v, s / v


def chain_map():
    """The sample's linear map per chain: rows (ẑ⁺₀, ẑ⁺₁, v) over the
    inputs (ẑ₀, ẑ₁, y, r₀, r₁, v_ref); identical for both chains."""
    k1, k2 = K
    tl1, tl2 = PERIOD * L[0], PERIOD * L[1]
    tk1, tk2 = PERIOD * k1, PERIOD * k2
    return [
        [1 - tl1, PERIOD, tl1, 0.0, 0.0, 0.0],
        [-tk1 - tl2, 1 - tk2, tl2, tk1, tk2, PERIOD],
        [-k1, -k2, 0.0, k1, k2, 1.0],
    ]


def plant_step(x, a, om):
    """The extended unicycle over one period with (a, ω) held: RK4, ten substeps."""
    def f(q):
        return (q[3] * math.cos(q[2]), q[3] * math.sin(q[2]), om, a)

    h = PERIOD / 10
    for _ in range(10):
        k1 = f(x)
        k2 = f([xi + h / 2 * d for xi, d in zip(x, k1)])
        k3 = f([xi + h / 2 * d for xi, d in zip(x, k2)])
        k4 = f([xi + h * d for xi, d in zip(x, k3)])
        x = [xi + h / 6 * (p + 2 * q + 2 * r + s) for xi, p, q, r, s in zip(x, k1, k2, k3, k4)]
    return x


class Clear:
    """The loop's arithmetic in floats (the reference trajectory)."""

    def setup(self):
        pass

    def reference(self, ref):
        return ref

    def sample(self, z_hat, y, feat, ref):
        out, v = [], []
        for i in range(2):
            (r0, r1), w = ref[i]
            inputs = (z_hat[i][0], z_hat[i][1], y[i], r0, r1, w)
            rows = [sum(m * u for m, u in zip(row, inputs)) for row in chain_map()]
            out.append(rows[:2])
            v.append(rows[2])
        c, s, cv, sv = feat
        return out, c * v[0] + s * v[1], cv * v[1] - sv * v[0]


class PerValue:
    """The paper's layout: one ciphertext per scalar, evaluated on the cloud."""

    def setup(self):
        self.ctx = ts.context(ts.SCHEME_TYPE.CKKS, poly_modulus_degree=1 << LOG_N,
                              coeff_mod_bit_sizes=[60, 40, 40, 60], n_threads=1)
        self.ctx.global_scale = 2 ** 40
        self.ctx.generate_relin_keys()
        e = self.enc
        self.k = [e(g) for g in K]
        self.t_k = [e(PERIOD * g) for g in K]
        self.t_l = [e(PERIOD * g) for g in L]

    def enc(self, x):
        return ts.ckks_vector(self.ctx, [x])

    def reference(self, ref):
        e = self.enc
        return [((e(r0), e(r1)), e(w), e(PERIOD * w)) for (r0, r1), w in ref]

    def sample(self, z_hat, y, feat, ref):
        e = self.enc
        zh = [[e(q) for q in chain] for chain in z_hat]
        ys = [e(q) for q in y]
        c, s, cv, sv = [e(q) for q in feat]
        nexts, v = [], []
        for i in range(2):
            (r0, r1), w, t_w = ref[i]
            d0, d1 = zh[i][0] - r0, zh[i][1] - r1
            v.append(w - self.k[0] * d0 - self.k[1] * d1)  # (15)
            t_v = t_w - self.t_k[0] * d0 - self.t_k[1] * d1  # T·v without a level
            innov = ys[i] - zh[i][0]
            nexts.append([zh[i][0] + zh[i][1] * PERIOD + self.t_l[0] * innov,
                          zh[i][1] + t_v + self.t_l[1] * innov])
        a = c * v[0] + s * v[1]
        om = cv * v[1] - sv * v[0]
        dec = lambda ct: ct.decrypt()[0]
        return [[dec(q) for q in chain] for chain in nexts], dec(a), dec(om)


class Packed:
    """One ciphertext each way: the lanes of the sample's linear map."""

    def setup(self):
        self.ctx = ts.context(ts.SCHEME_TYPE.CKKS, poly_modulus_degree=1 << LOG_N,
                              coeff_mod_bit_sizes=[60, 40, 60], n_threads=1)
        self.ctx.global_scale = 2 ** 40
        self.ctx.generate_relin_keys()
        m = chain_map()
        # Outputs: ẑ⁺ of chain 0 and 1 (6 lanes each), then a and ω (6 lanes per chain).
        coeffs = []
        for i in range(2):
            coeffs += m[0] + m[1]
        coeffs += (m[2] + m[2]) * 2
        self.coeffs = ts.ckks_vector(self.ctx, coeffs)

    def reference(self, ref):
        return ref

    def sample(self, z_hat, y, feat, ref):
        inputs = []
        for i in range(2):
            (r0, r1), w = ref[i]
            inputs.append([z_hat[i][0], z_hat[i][1], y[i], r0, r1, w])
        c, s, cv, sv = feat
        lanes = inputs[0] * 2 + inputs[1] * 2
        # a = c v₁ + s v₂, ω = −(sin θ̂/v) v₁ + (cos θ̂/v) v₂
        for f, u in ((c, inputs[0]), (s, inputs[1]), (-sv, inputs[0]), (cv, inputs[1])):
            lanes += [f * q for q in u]
        up = ts.ckks_vector(self.ctx, lanes)
        down = up * self.coeffs  # the cloud: one product
        got = down.decrypt()
        sums = [sum(got[6 * j:6 * j + 6]) for j in range(8)]
        nexts = [sums[0:2], sums[2:4]]
        return nexts, sums[4] + sums[5], sums[6] + sums[7]


def run(domain, steps):
    domain.setup()
    x = list(X0)
    z_hat = [[x[0], 0.0], [x[1], 0.0]]
    times, traj = [], []
    for k in range(steps):
        t = k * PERIOD
        ref = domain.reference(reference(t))  # off the critical path
        y = (x[0], x[1])
        start = time.perf_counter()
        feat = features(z_hat, x[3])
        z_hat, a, om = domain.sample(z_hat, y, feat, ref)
        times.append(time.perf_counter() - start)
        x = plant_step(x, a, om)
        traj.append(x)
    return times, traj


def main():
    global LOG_N
    steps = int(sys.argv[1]) if len(sys.argv) > 1 else 50
    layout = sys.argv[2] if len(sys.argv) > 2 else "per-value"
    LOG_N = int(sys.argv[3]) if len(sys.argv) > 3 else 14
    domains = {"per-value": PerValue, "packed": Packed}
    if layout not in domains:
        sys.exit(f"tenseal_loop.py: unknown layout {layout!r} (per-value or packed)")
    _, clear = run(Clear(), steps)
    times, enc = run(domains[layout](), steps)
    ms = sorted(1e3 * t for t in times)
    dev = [max(abs(e[j] - c[j]) for e, c in zip(enc, clear)) for j in range(4)]
    print(json.dumps({
        "peer": "tenseal", "layout": layout, "log_n": LOG_N, "steps": steps,
        "p50_ms": round(statistics.median(ms), 3),
        "p99_ms": round(ms[min(len(ms) - 1, math.ceil(0.99 * len(ms)) - 1)], 3),
        "max_dev": dict(zip("x y theta v".split(), (float(f"{d:.3e}") for d in dev))),
    }))


LOG_N = 14

if __name__ == "__main__":
    main()
