/* A lean reference step, the "floor" (benches/reference/floor.sh builds and runs it): the
 * throughput scene of `cloth_bench throughput --capsules 0` (an N x N hanging sheet, six spring
 * families with dashpots, gravity and drag, FB Euler at 0.5 ms), written as lean as AVX-512
 * intrinsics allow in cloth_sim's own layout: structure-of-arrays state, each family's springs
 * (p, p + offset) in 16 lanes, forces through a per-family scratch, particles in runs of 512
 * while their state is in L1. No capsules, no broad phase, no bookkeeping: what is left is the
 * arithmetic and memory traffic of such a step, written without the constraints our kernels keep
 * (no FMA, the same bits on every instruction set).
 *
 * Mode 0 is the physics (a square root and a division per spring). Mode 1 drops both
 * (the length is taken as its square; not physics): the cost of the loads, stores and the
 * other arithmetic alone, to show what the divider adds. Prints one JSON line.
 * Usage: spring_floor [N] [mode] [seconds] */
#include <immintrin.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#define RUN 512
#define NF 6

static double clock_s(clockid_t id) {
    struct timespec t;
    clock_gettime(id, &t);
    return t.tv_sec + 1e-9 * t.tv_nsec;
}

static float *vec(int n) {
    float *a = aligned_alloc(64, (size_t)((n * 4 + 63) / 64 * 64));
    memset(a, 0, (size_t)n * 4);
    return a;
}

typedef struct {
    int o, len;
    float *rest, *k, *c, *t[3]; /* t[a] + halo + p: spring p's force, axis a */
} Family;

/* Springs p0..p1 of f (whole vectors; the tail is padded with k = c = 0). */
static int halo; /* scratch slots before particle 0: the largest offset, in whole vectors */

static inline void springs(const Family *f, const float *s[6], int p0, int p1, int mode) {
    const int o = f->o;
    const __m512 one = _mm512_set1_ps(1.0f), lmin = _mm512_set1_ps(1e-9f);
    for (int p = p0; p < p1; p += 16) {
        __m512 d[3], dv = _mm512_setzero_ps();
        for (int a = 0; a < 3; a++)
            d[a] = _mm512_sub_ps(_mm512_loadu_ps(s[a] + p + o), _mm512_loadu_ps(s[a] + p));
        __m512 l2 = _mm512_fmadd_ps(d[2], d[2], _mm512_fmadd_ps(d[1], d[1], _mm512_mul_ps(d[0], d[0])));
        for (int a = 0; a < 3; a++)
            dv = _mm512_fmadd_ps(_mm512_sub_ps(_mm512_loadu_ps(s[3 + a] + p + o), _mm512_loadu_ps(s[3 + a] + p)), d[a], dv);
        __m512 l = mode == 0 ? _mm512_sqrt_ps(l2) : l2;
        __m512 inv = mode == 0 ? _mm512_div_ps(one, _mm512_max_ps(l, lmin)) : l;
        __m512 str = _mm512_sub_ps(l, _mm512_load_ps(f->rest + p));
        __m512 m = _mm512_mul_ps(_mm512_fmadd_ps(_mm512_load_ps(f->k + p), str,
                                                 _mm512_mul_ps(_mm512_mul_ps(_mm512_load_ps(f->c + p), dv), inv)), inv);
        for (int a = 0; a < 3; a++)
            _mm512_store_ps(f->t[a] + halo + p, _mm512_mul_ps(m, d[a]));
    }
}

int main(int argc, char **argv) {
    int n = argc > 1 ? atoi(argv[1]) : 64;
    int mode = argc > 2 ? atoi(argv[2]) : 0;
    double seconds = argc > 3 ? atof(argv[3]) : 2.0;
    int np = n * n, npad = (np + 15) / 16 * 16;
    halo = (2 * n + 15) / 16 * 16;
    float h = 0.0005f, sp = 1.0f / (n - 1), m = 0.3f / np, drag = 0.05f;
    /* State padded by the largest offset plus a vector, so every load is in bounds. */
    float *st[6];
    for (int a = 0; a < 6; a++) st[a] = vec(npad + 2 * n + 32);
    float *f3[3], *im = vec(npad), *ms = vec(npad), *area = vec(npad);
    for (int a = 0; a < 3; a++) f3[a] = vec(npad);
    for (int r = 0; r < n; r++)
        for (int c = 0; c < n; c++) {
            int p = r * n + c;
            st[0][p] = -0.5f + c * sp;
            st[2][p] = 1.0f - r * sp;
            ms[p] = m;
            area[p] = sp * sp;
            im[p] = (r == 0 && (c == 0 || c == n - 1)) ? 0.0f : 1.0f / m;
        }
    /* Stiffness as cloth_ref.c: 80 % of FB Euler's bound for 0.5 ms. */
    float ksum = m * powf(2.0f / (h / 0.8f), 2.0f) / 4.0f;
    float k1 = ksum / 12.0f, cc = 2.0f * 0.05f * sqrtf(k1 * m / 2.0f);
    int st6[NF][2] = {{0, 1}, {1, 0}, {1, 1}, {1, -1}, {0, 2}, {2, 0}};
    Family fam[NF];
    long nsprings = 0;
    for (int q = 0; q < NF; q++) {
        Family *f = &fam[q];
        f->o = st6[q][0] * n + st6[q][1];
        f->len = np - f->o;
        int lpad = (f->len + 15) / 16 * 16;
        f->rest = vec(lpad), f->k = vec(lpad), f->c = vec(lpad);
        for (int a = 0; a < 3; a++) f->t[a] = vec(halo + npad + 16);
        for (int p = 0; p < f->len; p++) {
            int c2 = p % n + st6[q][1];
            if (c2 < 0 || c2 >= n) continue; /* wraps a row: no spring */
            f->rest[p] = sp * sqrtf((float)(st6[q][0] * st6[q][0] + st6[q][1] * st6[q][1]));
            f->k[p] = k1;
            f->c[p] = cc;
            nsprings++;
        }
    }
    long substeps = 0;
    double t0 = 0, c0 = 0;
    int warm = (int)(0.1 / h);
    const __m512 g = _mm512_set1_ps(-9.81f), vd = _mm512_set1_ps(drag), hv = _mm512_set1_ps(h);
    for (long it = 0;; it++) {
        if (it == warm) { t0 = clock_s(CLOCK_MONOTONIC); c0 = clock_s(CLOCK_PROCESS_CPUTIME_ID); }
        const float *s[6] = {st[0], st[1], st[2], st[3], st[4], st[5]};
        for (int r0 = 0; r0 < npad; r0 += RUN) {
            int r1 = r0 + RUN < npad ? r0 + RUN : npad;
            for (int q = 0; q < NF; q++) {
                int e = r1 < fam[q].len ? r1 : (fam[q].len + 15) / 16 * 16;
                if (r0 < e) springs(&fam[q], s, r0, e, mode);
            }
            /* Gather: gravity and drag, then each family's springs at both ends. */
            for (int p = r0; p < r1; p += 16) {
                __m512 a = _mm512_load_ps(area + p), fm[3];
                fm[0] = _mm512_mul_ps(_mm512_mul_ps(a, vd), _mm512_sub_ps(_mm512_setzero_ps(), _mm512_load_ps(st[3] + p)));
                fm[1] = _mm512_mul_ps(_mm512_mul_ps(a, vd), _mm512_sub_ps(_mm512_setzero_ps(), _mm512_load_ps(st[4] + p)));
                fm[2] = _mm512_fnmadd_ps(_mm512_mul_ps(a, vd), _mm512_load_ps(st[5] + p), _mm512_mul_ps(_mm512_load_ps(ms + p), g));
                for (int q = 0; q < NF; q++)
                    for (int x = 0; x < 3; x++) {
                        const float *t = fam[q].t[x] + halo;
                        if (p < fam[q].len) fm[x] = _mm512_add_ps(fm[x], _mm512_load_ps(t + p));
                        fm[x] = _mm512_sub_ps(fm[x], _mm512_loadu_ps(t + p - fam[q].o));
                    }
                for (int x = 0; x < 3; x++) _mm512_store_ps(f3[x] + p, fm[x]);
            }
        }
        for (int p = 0; p < npad; p += 16) {
            __m512 w = _mm512_mul_ps(_mm512_load_ps(im + p), hv);
            for (int x = 0; x < 3; x++) {
                __m512 v = _mm512_fmadd_ps(_mm512_load_ps(f3[x] + p), w, _mm512_load_ps(st[3 + x] + p));
                _mm512_store_ps(st[3 + x] + p, v);
                _mm512_store_ps(st[x] + p, _mm512_fmadd_ps(v, hv, _mm512_load_ps(st[x] + p)));
            }
        }
        if (it >= warm) substeps++;
        if (it >= warm && substeps % 20 == 0 && clock_s(CLOCK_MONOTONIC) - t0 >= seconds) break;
    }
    double el = clock_s(CLOCK_MONOTONIC) - t0, ec = clock_s(CLOCK_PROCESS_CPUTIME_ID) - c0;
    double sum = 0;
    for (int p = 0; p < np; p++) sum += st[2][p];
    printf("{\"engine\":\"AVX-512 C floor\",\"mode\":\"%s\",\"grid\":%d,\"particles\":%d,"
           "\"springs\":%ld,\"capsules\":0,\"substeps\":%ld,\"seconds\":%.3f,\"cpu_seconds\":%.3f,"
           "\"particle_substeps_per_s\":%.4e,\"particle_substeps_per_cpu_s\":%.4e,\"mean_z\":%.4f}\n",
           mode == 0 ? "physics" : "no sqrt or division", n, np, nsprings, substeps, el, ec,
           np * (double)substeps / el, np * (double)substeps / ec, sum / np);
    return 0;
}
