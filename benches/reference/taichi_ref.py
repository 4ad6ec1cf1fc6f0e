"""Taichi's CPU backend on the throughput scene (benches/reference/compare.sh runs it).

The same scene and work as cloth_ref.c and `cloth_bench throughput`: an N x N hanging sheet with
structural, shear and bend springs (dashpots), 16 static capsules with a penalty force, FB Euler
at 0.5 ms. Springs gather per particle (Taichi's mass-spring demo style: each particle loops over
its 12 neighbours), one thread (`cpu_max_num_threads=1`). Prints one JSON line.
Usage: taichi_ref.py [N] [capsules] [seconds] [threads]
"""
import json
import math
import sys
import time

import taichi as ti

n = int(sys.argv[1]) if len(sys.argv) > 1 else 64
nc = int(sys.argv[2]) if len(sys.argv) > 2 else 16
seconds = float(sys.argv[3]) if len(sys.argv) > 3 else 2.0
threads = int(sys.argv[4]) if len(sys.argv) > 4 else 1
ti.init(arch=ti.cpu, cpu_max_num_threads=threads, default_fp=ti.f32, offline_cache=True)

h, sp = 0.0005, 1.0 / (n - 1)
m = 0.3 / (n * n)
ksum = m * (2.0 / (h / 0.8)) ** 2 / 4.0
k1 = ksum / 12.0
c1 = 2.0 * 0.05 * math.sqrt(k1 * m / 2.0)
kc = ksum / 4.0
cdamp = 2.0 * 0.5 * math.sqrt(kc * m)
thick = 0.005

x = ti.Vector.field(3, ti.f32, shape=(n, n))
v = ti.Vector.field(3, ti.f32, shape=(n, n))
force = ti.Vector.field(3, ti.f32, shape=(n, n))
caps = ti.Vector.field(3, ti.f32, shape=(max(nc, 1), 2))
offsets = [(0, 1), (1, 0), (1, 1), (1, -1), (0, 2), (2, 0)]
offsets += [(-a, -b) for a, b in offsets]
offs = ti.Vector.field(2, ti.i32, shape=len(offsets))

side = max(1, math.ceil(math.sqrt(nc)))
for k in range(nc):
    r, c = divmod(k, side)
    cx, cz = -0.5 + (c + 0.5) / side, 1.0 - (r + 0.5) / side
    cy, half = (0.03 if (r + c) % 2 == 0 else -0.03), 0.4 / side
    caps[k, 0] = [cx - half, cy, cz]
    caps[k, 1] = [cx + half, cy, cz]
for i, o in enumerate(offsets):
    offs[i] = o


@ti.kernel
def init():
    for r, c in x:
        x[r, c] = [-0.5 + c * sp, 0.0, 1.0 - r * sp]
        v[r, c] = [0.0, 0.0, 0.0]


@ti.kernel
def substep():
    for r, c in x:
        f = ti.Vector([0.0, 0.0, -9.81 * m])
        xi, vi = x[r, c], v[r, c]
        for q in ti.static(range(len(offsets))):
            rr, cc = r + offs[q][0], c + offs[q][1]
            if 0 <= rr < n and 0 <= cc < n:
                d = x[rr, cc] - xi
                l = d.norm()
                inv = 1.0 / ti.max(l, 1e-9)
                rest = sp * ti.sqrt(ti.cast(offs[q][0] ** 2 + offs[q][1] ** 2, ti.f32))
                dv = (v[rr, cc] - vi).dot(d)
                f += (k1 * (l - rest) + c1 * dv * inv) * inv * d
        for k in range(nc):
            a, b = caps[k, 0], caps[k, 1]
            ab = b - a
            t = ti.min(ti.max((xi - a).dot(ab) / ab.dot(ab), 0.0), 1.0)
            d = xi - (a + t * ab)
            dist = d.norm()
            pen = 0.05 + thick - dist
            if pen > 0 and dist > 1e-7:
                nrm = d / dist
                vn = vi.dot(nrm)
                fn = ti.max(kc * pen - cdamp * ti.min(vn, 0.0), 0.0)
                f += fn * nrm
        force[r, c] = f
    for r, c in x:
        pinned = r == 0 and (c == 0 or c == n - 1)
        if not pinned:
            v[r, c] += force[r, c] / m * h
            x[r, c] += v[r, c] * h


init()
for _ in range(int(0.1 / h)):
    substep()
ti.sync()
t0, c0 = time.perf_counter(), time.process_time()
steps = 0
while True:
    for _ in range(20):
        substep()
    ti.sync()
    steps += 20
    if time.perf_counter() - t0 >= seconds:
        break
el, ec = time.perf_counter() - t0, time.process_time() - c0
print(json.dumps({
    "engine": "Taichi " + ".".join(map(str, ti.__version__)) + f" CPU ({threads} thread)",
    "grid": n, "particles": n * n, "capsules": nc, "substeps": steps,
    "seconds": round(el, 3), "cpu_seconds": round(ec, 3),
    "particle_substeps_per_s": n * n * steps / el,
    "particle_substeps_per_cpu_s": n * n * steps / ec,
}))
