/* One controller step through the C ABI, timed from C: N steps per round at t = k Ts with the
 * measurement of the Rust bench (near the set point), the median round's cost per step as JSON.
 *
 *     bench_step SCENARIO.toml [ROUNDS]
 */
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "flexjoint.h"

static double now(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static int cmp(const void *a, const void *b) {
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

int main(int argc, char **argv) {
    enum { N = 1000000, MAX_ROUNDS = 101 };
    static char text[1 << 16];
    char error[256];
    double per_step[MAX_ROUNDS], sum = 0.0;
    int rounds = argc > 2 ? atoi(argv[2]) : 21, r;
    FILE *file = argc > 1 ? fopen(argv[1], "rb") : NULL;
    size_t n;
    FlexjointController *c;
    FlexjointOutput out;
    if (!file) return 2;
    n = fread(text, 1, sizeof text - 1, file);
    fclose(file);
    text[n] = '\0';
    if (rounds < 1 || rounds > MAX_ROUNDS) rounds = 21;
    c = flexjoint_controller_new(text, error, sizeof error);
    if (!c) {
        fprintf(stderr, "%s\n", error);
        return 2;
    }
    for (r = 0; r < rounds; r++) {
        long k;
        double t0;
        flexjoint_controller_reset(c);
        t0 = now();
        for (k = 0; k < N; k++) {
            flexjoint_controller_step(c, (double)k * 1e-4, 0.98, 0.01, 1.05, -0.02, &out, sizeof out);
            sum += out.tau_m;
        }
        per_step[r] = (now() - t0) / N;
    }
    qsort(per_step, (size_t)rounds, sizeof per_step[0], cmp);
    flexjoint_controller_free(c);
    printf("{\"c_abi_step_ns\": %.3f, \"checksum\": %.6g, \"footprint_bytes\": %zu}\n", per_step[rounds / 2] * 1e9, sum,
           flexjoint_controller_footprint());
    return 0;
}
