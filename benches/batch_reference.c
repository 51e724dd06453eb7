/* The vectorised C+OpenMP reference of `make bench`'s batch rows: the paper's closed loop
 * (proposed controller, both disturbances; the arithmetic of benches/src/lib.rs::flat_loop) for
 * many runs, as a careful C programmer would write such a batch for speed:
 *
 *   - runs in blocks of BLOCK, each block's parameters and states as structure-of-arrays;
 *   - one period of every run of a block in one lane loop that the compiler vectorises
 *     (`#pragma omp simd`), with glibc's vector sine (libmvec) for the disturbance sine and the
 *     plant's sin q, evaluated in every lane (no sharing of arguments between runs);
 *   - the blocks spread over threads by OpenMP (OMP_NUM_THREADS).
 *
 * It computes what the engine computes up to rounding (libmvec's sine, fused multiply-adds),
 * not bit for bit: tests/test_bench_reference.py checks its metrics against simulate_batch.
 *
 *   batch_reference --fields            print the per-run fields, one per line
 *   batch_reference PARAMS METRICS      run the runs of PARAMS, write METRICS, print JSON
 *
 * PARAMS (little-endian f64): n_runs, N_FIELDS, ts, steps, window_start, then n_runs
 * rows of N_FIELDS values in the order of FIELDS. METRICS: per run, the periods run and the 8
 * metrics of flat_loop (rms_e, max_e, iae, peak_tau_m, rms_track, max_sigma, tv_tau_m, tv_th_d).
 * Equations as in flat_loop: link law T-eq. 6, DOB T-eqs. 9-10, IDA-PBC eq. 27, ISMC T-eq. 17,
 * inertia reduction eq. 2, plant eq. 1 by RK4, metrics T-eqs. 20-26. */

#include <math.h>
#include <omp.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* sin has a vector variant in glibc's libmvec; its header says so only under -ffast-math, which
 * would also drop the NaN checks of the divergence test. The same declaration, made here. */
#pragma omp declare simd notinbranch
extern double sin(double);

/* Per-run parameters (benches/batch_reference.py writes them in this order). */
#define FIELDS(X)                                                                                 \
    X(inv_m) X(mgl) X(k) X(d) X(inv_b) X(model_k) X(model_d) X(ratio) X(b0) X(q_d) X(link_kp)   \
    X(link_kd) X(qa00) X(qa01) X(qa10) X(qa11) X(qb0) X(qb1) X(qc0) X(qc1) X(qd) X(qr0) X(qr1)   \
    X(ga00) X(ga01) X(ga02) X(ga10) X(ga11) X(ga12) X(ga20) X(ga21) X(ga22) X(gb0) X(gb1) X(gb2) \
    X(gc0) X(gc1) X(gc2) X(gd) X(gr0) X(gr1) X(gr2) X(kp_prime) X(kd) X(kf) X(d_max) X(f_amp)    \
    X(e_amp) X(omega) X(q0) X(dq0) X(th0) X(dth0) X(max_abs)

enum {
#define INDEX(name) F_##name,
    FIELDS(INDEX)
#undef INDEX
    N_FIELDS
};

static const char *const FIELD_NAMES[] = {
#define NAME(name) #name,
    FIELDS(NAME)
#undef NAME
};

/* Runs per block (-DBLOCK=... to try others). */
#ifndef BLOCK
#define BLOCK 64
#endif
#define N_METRICS 8

/* One block of runs: parameters, then the mutable state of each run. */
typedef struct {
#define MEMBER(name) double name[BLOCK];
    FIELDS(MEMBER)
#undef MEMBER
    double q[BLOCK], dq[BLOCK], th[BLOCK], dth[BLOCK];
    double x_q0[BLOCK], x_q1[BLOCK], x_g0[BLOCK], x_g1[BLOCK], x_g2[BLOCK], z4[BLOCK];
    double n_w[BLOCK], sum_e2[BLOCK], max_e[BLOCK], iae[BLOCK], peak[BLOCK], sum_tr2[BLOCK];
    double max_s[BLOCK], tv_u[BLOCK], tv_th[BLOCK], has_prev[BLOCK], u_prev[BLOCK], th_prev[BLOCK];
    double live[BLOCK], steps[BLOCK];
} Block;

/* The time grid, the same for every run. */
typedef struct {
    double ts, window_start;
    long steps;
} Grid;

/* Runs `first .. first + n` (n <= BLOCK) of `params` into `metrics`. */
static void run_block(const double *params, long first, int n, const Grid *g, double *metrics) {
    Block *b = aligned_alloc(64, sizeof(Block));
    if (!b) {
        fprintf(stderr, "batch_reference: out of memory for a block of %d runs\n", BLOCK);
        exit(1);
    }
    memset(b, 0, sizeof(Block));
    for (int l = 0; l < n; l++) {
        const double *row = params + (first + l) * N_FIELDS;
#define LOAD(name) b->name[l] = row[F_##name];
        FIELDS(LOAD)
#undef LOAD
    }
    const double ts = g->ts, h = g->ts, window_start = g->window_start;
    /* Period 0: the plant at its initial state, the filters at rest for its q (flat_loop). */
    for (int l = 0; l < n; l++) {
        b->q[l] = b->q0[l], b->dq[l] = b->dq0[l], b->th[l] = b->th0[l], b->dth[l] = b->dth0[l];
        b->x_q0[l] = b->qr0[l] * b->q[l], b->x_q1[l] = b->qr1[l] * b->q[l];
        b->x_g0[l] = b->gr0[l] * b->q[l], b->x_g1[l] = b->gr1[l] * b->q[l], b->x_g2[l] = b->gr2[l] * b->q[l];
        b->z4[l] = b->dth[l];
        b->live[l] = 1.0;
        b->steps[l] = (double)g->steps;
    }
    for (long k = 0; k < g->steps; k++) {
        const double t = k * ts;
        int any_live = 0;
#pragma omp simd reduction(| : any_live)
        for (int l = 0; l < n; l++) {
            const int live = b->live[l] != 0.0;
            const double q = b->q[l], dq = b->dq[l], th = b->th[l], dth = b->dth[l];
            /* Controller. */
            const double q_d = t >= 0.0 ? b->q_d[l] : 0.0;
            const double tau = b->model_k[l] * (th - q) + b->model_d[l] * (dth - dq);
            const double th_c = q_d + b->link_kp[l] * (q_d - q) + b->link_kd[l] * (0.0 - dq);
            const double g0 = b->x_g0[l], g1 = b->x_g1[l], g2 = b->x_g2[l], f0 = b->x_q0[l], f1 = b->x_q1[l];
            const double yg = b->gd[l] * q + b->gc0[l] * g0 + b->gc1[l] * g1 + b->gc2[l] * g2;
            /* Q's output before its input th_d is known: Q is strictly proper (qd = 0, which
             * batch_reference.py checks), as flat_loop assumes. */
            const double yq = b->qc0[l] * f0 + b->qc1[l] * f1;
            const double dhat = yg - yq;
            const double th_d = th_c - dhat;
            const double ng0 = b->gb0[l] * q + b->ga00[l] * g0 + b->ga01[l] * g1 + b->ga02[l] * g2;
            const double ng1 = b->gb1[l] * q + b->ga10[l] * g0 + b->ga11[l] * g1 + b->ga12[l] * g2;
            const double ng2 = b->gb2[l] * q + b->ga20[l] * g0 + b->ga21[l] * g1 + b->ga22[l] * g2;
            const double nq0 = b->qb0[l] * th_d + b->qa00[l] * f0 + b->qa01[l] * f1;
            const double nq1 = b->qb1[l] * th_d + b->qa10[l] * f0 + b->qa11[l] * f1;
            const double u0 = b->kd[l] * dth + b->kp_prime[l] * (th - th_d) + b->kf[l] * (th - q);
            const double sigma = (dth - b->z4[l]) / b->b0[l];
            const double sw = sigma > 0.0 ? 1.0 : (sigma < 0.0 ? -1.0 : 0.0);
            const double z4 = b->z4[l] + ts * (u0 - tau) / b->b0[l];
            const double u_d = -b->d_max[l] * sw;
            const double tau_m = b->ratio[l] * (u0 + u_d) + (1.0 - b->ratio[l]) * tau;
            const double max_abs = b->max_abs[l];
            const int torque_ok = live & (fabs(tau_m) <= max_abs);
            /* Metrics. */
            const double e = q - q_d, ae = fabs(e), at = fabs(tau_m);
            const int in_window = torque_ok & (t + 0.5 * ts >= window_start);
            const double track = th - th_d, as = fabs(sigma);
            const int prev = in_window & (b->has_prev[l] != 0.0);
            b->iae[l] += torque_ok ? ae * ts : 0.0;
            b->peak[l] = torque_ok & (at > b->peak[l]) ? at : b->peak[l];
            b->n_w[l] += in_window ? 1.0 : 0.0;
            b->sum_e2[l] += in_window ? e * e : 0.0;
            b->max_e[l] = in_window & (ae > b->max_e[l]) ? ae : b->max_e[l];
            b->sum_tr2[l] += in_window ? track * track : 0.0;
            b->max_s[l] = in_window & (as > b->max_s[l]) ? as : b->max_s[l];
            b->tv_u[l] += prev ? fabs(tau_m - b->u_prev[l]) : 0.0;
            b->tv_th[l] += prev ? fabs(th_d - b->th_prev[l]) : 0.0;
            b->has_prev[l] = in_window ? 1.0 : b->has_prev[l];
            b->u_prev[l] = in_window ? tau_m : b->u_prev[l];
            b->th_prev[l] = in_window ? th_d : b->th_prev[l];
            /* Plant eq. 1: one RK4 step with tau_m held, the disturbances at the stage times. */
            const double k_ = b->k[l], d_ = b->d[l], mgl = b->mgl[l], inv_m = b->inv_m[l], inv_b = b->inv_b[l];
            const double fa = b->f_amp[l], ea = b->e_amp[l], w = b->omega[l];
            const double s1 = sin(w * t), s2 = sin(w * (t + 0.5 * h)), s4 = sin(w * (t + h));
#define SPRING(a0, a1, a2, a3) (k_ * ((a2) - (a0)) + d_ * ((a3) - (a1)))
            const double j1 = SPRING(q, dq, th, dth);
            const double k1q = dq, k1w = (j1 + ea * s1 - mgl * sin(q)) * inv_m, k1t = dth, k1v = (tau_m + fa * s1 - j1) * inv_b;
            const double q2 = q + 0.5 * h * k1q, w2 = dq + 0.5 * h * k1w, t2 = th + 0.5 * h * k1t, v2 = dth + 0.5 * h * k1v;
            const double j2 = SPRING(q2, w2, t2, v2);
            const double k2q = w2, k2w = (j2 + ea * s2 - mgl * sin(q2)) * inv_m, k2t = v2, k2v = (tau_m + fa * s2 - j2) * inv_b;
            const double q3 = q + 0.5 * h * k2q, w3 = dq + 0.5 * h * k2w, t3 = th + 0.5 * h * k2t, v3 = dth + 0.5 * h * k2v;
            const double j3 = SPRING(q3, w3, t3, v3);
            const double k3q = w3, k3w = (j3 + ea * s2 - mgl * sin(q3)) * inv_m, k3t = v3, k3v = (tau_m + fa * s2 - j3) * inv_b;
            const double q4 = q + h * k3q, w4 = dq + h * k3w, t4 = th + h * k3t, v4 = dth + h * k3v;
            const double j4 = SPRING(q4, w4, t4, v4);
            const double k4q = w4, k4w = (j4 + ea * s4 - mgl * sin(q4)) * inv_m, k4t = v4, k4v = (tau_m + fa * s4 - j4) * inv_b;
#undef SPRING
            const double nq = q + h / 6.0 * (k1q + 2.0 * k2q + 2.0 * k3q + k4q);
            const double ndq = dq + h / 6.0 * (k1w + 2.0 * k2w + 2.0 * k3w + k4w);
            const double nth = th + h / 6.0 * (k1t + 2.0 * k2t + 2.0 * k3t + k4t);
            const double ndth = dth + h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
            const int state_ok = (fabs(nq) <= max_abs) & (fabs(ndq) <= max_abs) & (fabs(nth) <= max_abs) & (fabs(ndth) <= max_abs);
            /* A run stopped by its torque keeps the state it had, one stopped by its state keeps that
             * state (as flat_loop); the periods run are counted as flat_loop counts them. */
            b->steps[l] = live & !torque_ok ? (double)k : (torque_ok & !state_ok ? (double)(k + 1) : b->steps[l]);
            b->q[l] = torque_ok ? nq : q, b->dq[l] = torque_ok ? ndq : dq;
            b->th[l] = torque_ok ? nth : th, b->dth[l] = torque_ok ? ndth : dth;
            b->x_g0[l] = torque_ok ? ng0 : g0, b->x_g1[l] = torque_ok ? ng1 : g1, b->x_g2[l] = torque_ok ? ng2 : g2;
            b->x_q0[l] = torque_ok ? nq0 : f0, b->x_q1[l] = torque_ok ? nq1 : f1;
            b->z4[l] = torque_ok ? z4 : b->z4[l];
            const int still = torque_ok & state_ok;
            b->live[l] = still ? 1.0 : 0.0;
            any_live |= still;
        }
        if (!any_live) break;
    }
    for (int l = 0; l < n; l++) {
        double *m = metrics + (first + l) * (N_METRICS + 1);
        /* A run stopped before the metrics window has no window metrics (NaN, as the engine's). */
        const double window = b->n_w[l] * ts, empty = b->n_w[l] > 0.0 ? 0.0 : NAN;
        m[0] = b->steps[l];
        m[1] = sqrt(b->sum_e2[l] / b->n_w[l]), m[2] = b->max_e[l] + empty, m[3] = b->iae[l], m[4] = b->peak[l];
        m[5] = sqrt(b->sum_tr2[l] / b->n_w[l]), m[6] = b->max_s[l] + empty, m[7] = b->tv_u[l] / window;
        m[8] = b->tv_th[l] / window;
    }
    free(b);
}

static double *read_file(const char *path, long *count) {
    FILE *f = fopen(path, "rb");
    if (!f) return NULL;
    fseek(f, 0, SEEK_END);
    *count = ftell(f) / (long)sizeof(double);
    rewind(f);
    double *data = malloc(*count * sizeof(double));
    if (data && fread(data, sizeof(double), *count, f) != (size_t)*count) data = (free(data), NULL);
    fclose(f);
    return data;
}

int main(int argc, char **argv) {
    if (argc == 2 && strcmp(argv[1], "--fields") == 0) {
        for (int i = 0; i < N_FIELDS; i++) printf("%s\n", FIELD_NAMES[i]);
        return 0;
    }
    if (argc != 3) {
        fprintf(stderr, "usage: %s --fields | PARAMS METRICS\n", argv[0]);
        return 2;
    }
    long count;
    double *file = read_file(argv[1], &count);
    if (!file || count < 5 || file[1] != N_FIELDS || count != 5 + (long)file[0] * N_FIELDS) {
        fprintf(stderr, "%s: not a parameter file of %d fields per run\n", argv[1], N_FIELDS);
        return 2;
    }
    const long runs = (long)file[0];
    const Grid grid = {.ts = file[2], .steps = (long)file[3], .window_start = file[4]};
    const double *params = file + 5;
    double *metrics = calloc(runs * (N_METRICS + 1), sizeof(double));
    if (!metrics) {
        fprintf(stderr, "batch_reference: out of memory for the metrics of %ld runs\n", runs);
        return 1;
    }
    const long blocks = (runs + BLOCK - 1) / BLOCK;
    const double t0 = omp_get_wtime();
#pragma omp parallel for schedule(dynamic)
    for (long i = 0; i < blocks; i++) {
        const long first = i * BLOCK;
        run_block(params, first, (int)(runs - first < BLOCK ? runs - first : BLOCK), &grid, metrics);
    }
    const double wall = omp_get_wtime() - t0;
    double steps = 0.0;
    for (long r = 0; r < runs; r++) steps += metrics[r * (N_METRICS + 1)];
    FILE *out = fopen(argv[2], "wb");
    if (!out || fwrite(metrics, sizeof(double), runs * (N_METRICS + 1), out) != (size_t)(runs * (N_METRICS + 1))) {
        fprintf(stderr, "%s: could not write the metrics\n", argv[2]);
        return 1;
    }
    fclose(out);
    printf("{\"wall\": %.6f, \"runs\": %ld, \"steps\": %.0f, \"threads\": %d}\n", wall, runs, steps, omp_get_max_threads());
    free(metrics);
    free(file);
    return 0;
}
