/* A plain scalar C reference of the throughput scene (benches/reference/compare.sh builds it):
 * an N x N hanging sheet, 1 m x 1 m, 0.3 kg, pinned at its top corners; structural, shear and
 * bend springs with dashpots as an index list (scatter-add); 16 static capsules (radius 0.05 m)
 * laid as in scene::throughput_capsules; every particle tested against every capsule with a
 * penalty force; symplectic (FB) Euler at 0.5 ms. The same work per particle-substep as
 * `cloth_bench throughput`, written the obvious way. Prints one JSON line.
 * Usage: cloth_ref [N] [capsules] [seconds] */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

typedef struct { int i, j; float rest, k, c; } Spring;
typedef struct { float a[3], b[3], r; } Cap;

static double clock_s(clockid_t id) {
    struct timespec t;
    clock_gettime(id, &t);
    return t.tv_sec + 1e-9 * t.tv_nsec;
}
static double now(void) { return clock_s(CLOCK_MONOTONIC); }
/* CPU time of this process: the measure that holds on a shared machine. */
static double cpu(void) { return clock_s(CLOCK_PROCESS_CPUTIME_ID); }

int main(int argc, char **argv) {
    int n = argc > 1 ? atoi(argv[1]) : 64;
    int nc = argc > 2 ? atoi(argv[2]) : 16;
    double seconds = argc > 3 ? atof(argv[3]) : 2.0;
    int np = n * n;
    float h = 0.0005f, sp = 1.0f / (n - 1), m = 0.3f / np;
    float *x = calloc(np, 4), *y = calloc(np, 4), *z = calloc(np, 4);
    float *vx = calloc(np, 4), *vy = calloc(np, 4), *vz = calloc(np, 4);
    float *fx = calloc(np, 4), *fy = calloc(np, 4), *fz = calloc(np, 4), *im = calloc(np, 4);
    for (int r = 0; r < n; r++)
        for (int c = 0; c < n; c++) {
            int p = r * n + c;
            x[p] = -0.5f + c * sp; y[p] = 0.0f; z[p] = 1.0f - r * sp;
            im[p] = (r == 0 && (c == 0 || c == n - 1)) ? 0.0f : 1.0f / m;
        }
    /* Stiffness at 80 % of FB Euler's bound for 0.5 ms: k_sum/m = (2/(h/0.8))^2 / 4. */
    float ksum = m * powf(2.0f / (h / 0.8f), 2.0f) / 4.0f;
    float k1 = ksum / 12.0f, zeta = 0.05f, cc = 2.0f * zeta * sqrtf(k1 * m / 2.0f);
    Spring *s = malloc(sizeof(Spring) * 6 * np);
    int ns = 0;
    int st[6][2] = {{0, 1}, {1, 0}, {1, 1}, {1, -1}, {0, 2}, {2, 0}};
    for (int r = 0; r < n; r++)
        for (int c = 0; c < n; c++)
            for (int q = 0; q < 6; q++) {
                int rr = r + st[q][0], c2 = c + st[q][1];
                if (rr >= n || c2 < 0 || c2 >= n) continue;
                Spring e = {r * n + c, rr * n + c2, 0, k1, cc};
                e.rest = sp * sqrtf((float)(st[q][0] * st[q][0] + st[q][1] * st[q][1]));
                s[ns++] = e;
            }
    Cap *cap = malloc(sizeof(Cap) * (nc > 0 ? nc : 1));
    int side = (int)ceil(sqrt((double)nc));
    if (side < 1) side = 1;
    for (int k = 0; k < nc; k++) {
        int r = k / side, c = k % side;
        float cx = -0.5f + (c + 0.5f) / side, cz = 1.0f - (r + 0.5f) / side;
        float cy = (r + c) % 2 == 0 ? 0.03f : -0.03f, half = 0.4f / side;
        Cap e = {{cx - half, cy, cz}, {cx + half, cy, cz}, 0.05f};
        cap[k] = e;
    }
    float kc = ksum / 4.0f, thick = 0.005f, cdamp = 2.0f * 0.5f * sqrtf(kc * m);
    long substeps = 0;
    double t0 = 0, c0 = 0;
    int warm = (int)(0.1 / h);
    for (long it = 0;; it++) {
        if (it == warm) { t0 = now(); c0 = cpu(); }
        for (int p = 0; p < np; p++) { fx[p] = 0; fy[p] = 0; fz[p] = -9.81f * m; }
        for (int e = 0; e < ns; e++) {
            int i = s[e].i, j = s[e].j;
            float dx = x[j] - x[i], dy = y[j] - y[i], dz = z[j] - z[i];
            float l = sqrtf(dx * dx + dy * dy + dz * dz), inv = 1.0f / fmaxf(l, 1e-9f);
            float dv = (vx[j] - vx[i]) * dx + (vy[j] - vy[i]) * dy + (vz[j] - vz[i]) * dz;
            float f = (s[e].k * (l - s[e].rest) + s[e].c * dv * inv) * inv;
            fx[i] += f * dx; fy[i] += f * dy; fz[i] += f * dz;
            fx[j] -= f * dx; fy[j] -= f * dy; fz[j] -= f * dz;
        }
        for (int p = 0; p < np; p++)
            for (int k = 0; k < nc; k++) {
                const Cap *q = &cap[k];
                float ab[3] = {q->b[0] - q->a[0], q->b[1] - q->a[1], q->b[2] - q->a[2]};
                float pa[3] = {x[p] - q->a[0], y[p] - q->a[1], z[p] - q->a[2]};
                float t = (pa[0] * ab[0] + pa[1] * ab[1] + pa[2] * ab[2]) /
                          (ab[0] * ab[0] + ab[1] * ab[1] + ab[2] * ab[2]);
                t = t < 0 ? 0 : t > 1 ? 1 : t;
                float d[3] = {pa[0] - t * ab[0], pa[1] - t * ab[1], pa[2] - t * ab[2]};
                float dist = sqrtf(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
                float pen = q->r + thick - dist;
                if (pen > 0 && dist > 1e-7f) {
                    float nx = d[0] / dist, ny = d[1] / dist, nz = d[2] / dist;
                    float vn = vx[p] * nx + vy[p] * ny + vz[p] * nz;
                    float fn = kc * pen - cdamp * fminf(vn, 0.0f);
                    fn = fmaxf(fn, 0.0f);
                    fx[p] += fn * nx; fy[p] += fn * ny; fz[p] += fn * nz;
                }
            }
        for (int p = 0; p < np; p++) {
            vx[p] += fx[p] * im[p] * h; vy[p] += fy[p] * im[p] * h; vz[p] += fz[p] * im[p] * h;
            x[p] += vx[p] * h; y[p] += vy[p] * h; z[p] += vz[p] * h;
        }
        if (it >= warm) substeps++;
        if (it >= warm && substeps % 20 == 0 && now() - t0 >= seconds) break;
    }
    double el = now() - t0, ec = cpu() - c0;
    double sum = 0;
    for (int p = 0; p < np; p++) sum += z[p];
    printf("{\"engine\":\"scalar C\",\"grid\":%d,\"particles\":%d,\"springs\":%d,\"capsules\":%d,"
           "\"substeps\":%ld,\"seconds\":%.3f,\"cpu_seconds\":%.3f,\"particle_substeps_per_s\":%.4e,"
           "\"particle_substeps_per_cpu_s\":%.4e,\"mean_z\":%.4f}\n",
           n, np, ns, nc, substeps, el, ec, np * (double)substeps / el,
           np * (double)substeps / ec, sum / np);
    return 0;
}
