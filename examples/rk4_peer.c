/* The naive peer of the closed-loop FMU (examples/benchmark.py builds and runs it): the same
 * equations written plainly in C and integrated with classical RK4 at a fixed step, the way a
 * hand-written simulation would do it. It sets the scale the FMU's cost is compared against.
 *
 *   rk4_peer STOP STEP SUBSTEPS CHIRP_DURATION REPEATS [--accuracy]
 *
 * The paper's scenario with the default parameters (Table I, azimuth J = 0.08 kg.m2), the
 * benchmark's settings el_K_p = 130, el_K_i = 1600, omega_el_0 = 0.2 rad/s, omega_el_ref =
 * 0.2 rad/s, ff_mode 1, a_B = (0, 0, chirp(t_k)) held over each communication step like the
 * FMU's input. Per step of STEP seconds the controller samples (PI with saturation and
 * conditional integration, eq 21's feedforward), then the plant (eqs 4-12: unbalance, LuGre,
 * DC drives) takes SUBSTEPS RK4 steps with the voltage held. Every right-hand side takes its
 * sines, cosines and exponentials from libm. The azimuth PI gains are the model crate's
 * default design (design_pi, 10 Hz crossover); model/tests/integrator.rs runs the same RK4
 * closed loop against the FMU's integrator.
 *
 * Prints one line per repeat: "loop_s=<wall> steps=<n> rms_out0_minus_0.2=<RMS of omega_el -
 * 0.2 for t >= 1 s> final_out0=<omega_el at STOP>", the RMS comparable with the FMU's; with
 * --accuracy then "rate_error=<largest rate difference from a run with 4 times the substeps>".
 */
#define _POSIX_C_SOURCE 199309L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

enum { PSI, OMEGA_AZ, I_AZ, Z_AZ, THETA, OMEGA_EL, I_EL, Z_EL, N };

typedef struct {
    double j, k_t, k_e, r, l;
    double t_c, t_s, omega_s, sigma_0, sigma_1, sigma_2;
} Axis;

static const Axis AZ = {0.08, 0.284, 0.284, 16.5, 6.3e-3, 0.03, 0.0664, 0.05, 328.0, 2.97, 0.0644};
static const Axis EL = {0.0455, 0.284, 0.284, 16.5, 6.3e-3, 0.03, 0.0664, 0.05, 328.0, 2.97, 0.0644};
static const double G = 9.81, M_E = 3.0, R_EX = 1e-3, R_EY = 0.0, R_EZ = 2e-3; /* r_A = 0 */
static const double U_MAX = 26.0;

static double paper_chirp(double t, double duration) {
    return 9.81 + 8.0 * sin(2.0 * M_PI * (0.1 * t + (10.0 - 0.1) * t * t / (2.0 * duration)));
}

static double lugre_g(const Axis *a, double v) {
    double x = v / a->omega_s;
    return (a->t_c + (a->t_s - a->t_c) * exp(-x * x)) / a->sigma_0;
}

/* One axis: d(angle, Omega, i, z)/dt at joint rate v under voltage u and unbalance torque tb. */
static void axis_rhs(const Axis *a, const double *x, double u, double tb, double *dx) {
    double v = x[1], i = x[2], z = x[3];
    double z_dot = v - fabs(v) * z / lugre_g(a, v);
    double t_f = a->sigma_0 * z + a->sigma_1 * z_dot + a->sigma_2 * v;
    dx[0] = v;
    dx[1] = (a->k_t * i + tb - t_f) / a->j;
    dx[2] = (u - a->r * i - a->k_e * v) / a->l;
    dx[3] = z_dot;
}

/* The carrier at rest in rotation (w_B = 0), so the joint rates are the inertial rates. */
static void rhs(const double *x, const double *u, const double *a_b, double *dx) {
    double sp = sin(x[PSI]), cp = cos(x[PSI]), st = sin(x[THETA]), ct = cos(x[THETA]);
    double a_ax = cp * a_b[0] + sp * a_b[1], a_ay = -sp * a_b[0] + cp * a_b[1], a_az = a_b[2];
    double a_ex = ct * a_ax - st * a_az, a_ez = st * a_ax + ct * a_az;
    double p_x = M_E * (ct * R_EX + st * R_EZ), p_y = M_E * R_EY;
    double t_az = p_x * a_ay - p_y * a_ax; /* eq 7 (r_A = 0) */
    double t_el = M_E * (R_EZ * a_ex - R_EX * a_ez); /* eq 6 */
    axis_rhs(&AZ, x, u[0], t_az, dx);
    axis_rhs(&EL, x + 4, u[1], t_el, dx + 4);
}

static double pi_step(double k_p, double k_i, double t, double e, double *integral, double u_ff) {
    double raw = k_p * e + *integral + u_ff;
    double u = raw > U_MAX ? U_MAX : (raw < -U_MAX ? -U_MAX : raw);
    int winding_up = fabs(raw) > U_MAX && e * (raw > 0 ? 1.0 : -1.0) * (k_i > 0 ? 1.0 : -1.0) > 0;
    if (!winding_up) *integral += k_i * t * e;
    return u;
}

static double now(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

/* One run of n communication steps of `step` s with `substeps` RK4 steps each; writes the rates
 * (omega_az, omega_el) after each step to `rates` (2 n values) and returns the RMS of
 * omega_el - 0.2 over t >= 1 s. */
static double run(long n, double step, long substeps, double chirp, double *rates) {
    const double el_kp = 130.0, el_ki = 1600.0, az_kp = 296.70226086415477, az_ki = 3728.470572137244;
    const double scale = M_E * G * EL.r / EL.k_t, ff_a = scale * R_EZ, ff_b = scale * R_EX; /* eq 17 */
    double x[N] = {0}, integral[2] = {0}, sum2 = 0.0;
    long counted = 0;
    x[OMEGA_EL] = 0.2;
    x[Z_EL] = lugre_g(&EL, 0.2); /* steady bristle state at the initial joint rate */
    double h = step / substeps;
    for (long k = 0; k < n; ++k) {
        double t = k * step;
        double a_b[3] = {0.0, 0.0, paper_chirp(t, chirp)};
        /* Eq 21: u_ff = (B a_Ez - A a_Ex) / g, a_E = R_B^E(psi, theta) a_B. */
        double sp = sin(x[PSI]), cp = cos(x[PSI]), st = sin(x[THETA]), ct = cos(x[THETA]);
        double a_ex = cp * ct * a_b[0] + ct * sp * a_b[1] - st * a_b[2];
        double a_ez = cp * st * a_b[0] + sp * st * a_b[1] + ct * a_b[2];
        double u_ff = (ff_b * a_ez - ff_a * a_ex) / G;
        double u[2] = {pi_step(az_kp, az_ki, step, 0.0 - x[OMEGA_AZ], &integral[0], 0.0),
                       pi_step(el_kp, el_ki, step, 0.2 - x[OMEGA_EL], &integral[1], u_ff)};
        for (long s = 0; s < substeps; ++s) {
            double k1[N], k2[N], k3[N], k4[N], y[N];
            rhs(x, u, a_b, k1);
            for (int i = 0; i < N; ++i) y[i] = x[i] + 0.5 * h * k1[i];
            rhs(y, u, a_b, k2);
            for (int i = 0; i < N; ++i) y[i] = x[i] + 0.5 * h * k2[i];
            rhs(y, u, a_b, k3);
            for (int i = 0; i < N; ++i) y[i] = x[i] + h * k3[i];
            rhs(y, u, a_b, k4);
            for (int i = 0; i < N; ++i) x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
        rates[2 * k] = x[OMEGA_AZ];
        rates[2 * k + 1] = x[OMEGA_EL];
        if ((k + 1) * step >= 1.0 - 1e-12) {
            double e = x[OMEGA_EL] - 0.2;
            sum2 += e * e;
            ++counted;
        }
    }
    return sqrt(sum2 / (counted ? counted : 1));
}

int main(int argc, char **argv) {
    int accuracy = argc == 7 && strcmp(argv[6], "--accuracy") == 0;
    if (argc != 6 && !accuracy) {
        fprintf(stderr, "usage: %s STOP STEP SUBSTEPS CHIRP_DURATION REPEATS [--accuracy]\n", argv[0]);
        return 2;
    }
    double stop = atof(argv[1]), step = atof(argv[2]), chirp = atof(argv[4]);
    long substeps = atol(argv[3]), n = lround(stop / step);
    int repeats = atoi(argv[5]);
    double *rates = malloc(2 * n * sizeof *rates), *fine = malloc(2 * n * sizeof *fine);
    if (!rates || !fine) return 1;
    for (int rep = 0; rep < repeats; ++rep) {
        double t1 = now();
        double rms = run(n, step, substeps, chirp, rates);
        double t2 = now();
        printf("loop_s=%.6f steps=%ld rms_out0_minus_0.2=%.9e final_out0=%.12e\n", t2 - t1, n, rms, rates[2 * n - 1]);
    }
    if (accuracy) {
        /* Its own accuracy: the largest rate difference from a run with 4 times the substeps. */
        run(n, step, 4 * substeps, chirp, fine);
        double worst = 0.0;
        for (long i = 0; i < 2 * n; ++i) worst = fmax(worst, fabs(rates[i] - fine[i]));
        printf("rate_error=%.3e\n", worst);
    }
    free(rates);
    free(fine);
    return 0;
}
