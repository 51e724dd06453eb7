/* A closed loop in C around the flexjoint controller: the program's own one-link flexible-joint
 * plant (paper eq. 1, Table 2, both disturbances of Figs. 6-7), integrated by RK4 at Ts with the
 * motor torque held between control periods, and the controller of a scenario file, created and
 * stepped through the C ABI (flexjoint.h). Writes the trajectory as CSV, one row per period: the
 * time, the measured state handed to the controller and its output.
 *
 *     closed_loop SCENARIO.toml OUT.csv [T_SECONDS]
 *
 * Exit status 0, 1 on a non-OK step status, 2 on bad arguments or a scenario the library refuses.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include "flexjoint.h"

/* The plant: paper Table 2. */
static const double M = 0.441, MGL = 41.16, K = 100.0, D = 1.232, B = 0.55;
static const double TS = 1e-4; /* the scenario's sim.Ts [s] */

/* Disturbances of Figs. 6-7: matched tau_f on the motor, mismatched tau_ext on the link. */
static double tau_f(double t) { return 100.0 * sin(5.0 * t); }
static double tau_ext(double t) { return 10.0 * sin(5.0 * t); }

/* x' = f(t, x, tau_m), x = (q, q', th, th') (eq. 1). */
static void f(double t, const double x[4], double tau_m, double dx[4]) {
    double joint = K * (x[2] - x[0]) + D * (x[3] - x[1]);
    dx[0] = x[1];
    dx[1] = (joint + tau_ext(t) - MGL * sin(x[0])) / M;
    dx[2] = x[3];
    dx[3] = (tau_m + tau_f(t) - joint) / B;
}

/* One RK4 step of length h from t, tau_m held. */
static void rk4(double t, double x[4], double tau_m, double h) {
    double k1[4], k2[4], k3[4], k4[4], y[4];
    int i;
    f(t, x, tau_m, k1);
    for (i = 0; i < 4; i++) y[i] = x[i] + 0.5 * h * k1[i];
    f(t + 0.5 * h, y, tau_m, k2);
    for (i = 0; i < 4; i++) y[i] = x[i] + 0.5 * h * k2[i];
    f(t + 0.5 * h, y, tau_m, k3);
    for (i = 0; i < 4; i++) y[i] = x[i] + h * k3[i];
    f(t + h, y, tau_m, k4);
    for (i = 0; i < 4; i++) x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
}

static char *read_file(const char *path) {
    FILE *file = fopen(path, "rb");
    char *text;
    long n;
    if (!file) return NULL;
    fseek(file, 0, SEEK_END);
    n = ftell(file);
    rewind(file);
    text = malloc((size_t)n + 1);
    if (text && fread(text, 1, (size_t)n, file) == (size_t)n) {
        text[n] = '\0';
    } else {
        free(text);
        text = NULL;
    }
    fclose(file);
    return text;
}

int main(int argc, char **argv) {
    char error[256];
    char *scenario;
    FlexjointController *controller;
    FlexjointOutput out;
    FILE *csv;
    double x[4] = {0.0, 0.0, 0.0, 0.0};
    double horizon = argc > 3 ? atof(argv[3]) : 10.0;
    long k, steps = lround(horizon / TS);
    int bad = 0;

    if (argc < 3) {
        fprintf(stderr, "usage: %s SCENARIO.toml OUT.csv [T_SECONDS]\n", argv[0]);
        return 2;
    }
    scenario = read_file(argv[1]);
    if (!scenario) {
        fprintf(stderr, "%s: cannot read %s\n", argv[0], argv[1]);
        return 2;
    }
    /* Create: all the allocation happens here; the message names the key on bad input. */
    controller = flexjoint_controller_new(scenario, error, sizeof error);
    free(scenario);
    if (!controller) {
        fprintf(stderr, "%s: %s\n", argv[0], error);
        return 2;
    }
    csv = fopen(argv[2], "w");
    if (!csv) {
        fprintf(stderr, "%s: cannot write %s\n", argv[0], argv[2]);
        flexjoint_controller_free(controller);
        return 2;
    }
    fprintf(csv, "t,q,dq,th,dth,tau_m,q_d,th_d,tau,u0,u_d,sigma,dhat,status\n");
    for (k = 0; k < steps; k++) {
        double t = (double)k * TS;
        /* One control period: measure, step (allocation-free), apply tau_m until the next. */
        int rc = flexjoint_controller_step(controller, t, x[0], x[1], x[2], x[3], &out, sizeof out);
        if (rc != FLEXJOINT_RESULT_OK) {
            fprintf(stderr, "%s: step %ld: error %d\n", argv[0], k, rc);
            bad = 1;
            break;
        }
        if (out.status != FLEXJOINT_STATUS_OK) bad = 1; /* out.tau_m is the fault policy's torque */
        fprintf(csv, "%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%u\n", t,
                x[0], x[1], x[2], x[3], out.tau_m, out.q_d, out.th_d, out.tau, out.u0, out.u_d, out.sigma,
                out.dhat, (unsigned)out.status);
        rk4(t, x, out.tau_m, TS);
    }
    fclose(csv);
    flexjoint_controller_free(controller);
    printf("flexjoint %s: %ld periods, q(T) = %.6f rad; controller footprint %zu bytes\n", flexjoint_version(), steps,
           x[0], flexjoint_controller_footprint());
    return bad;
}
