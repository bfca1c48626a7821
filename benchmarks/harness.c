/* C timing harness of the benchmark suite: the generated controller alone, the
 * generated plant alone, and controller + plant per period, with no Python.
 *
 * Built by `python -m benchmarks` (benchmarks/__main__.py) into a temporary
 * directory with the system C compiler and the flags nsctrl builds its extension
 * with (-O3 -fno-math-errno -std=c99):
 *
 *   cc -O3 -fno-math-errno -std=c99 -I<tmp> -I<generated> \
 *      -DNSCTRL_SCENARIO='"scenario.h"' -DNSCTRL_FK=nsctrl_<id>_fk (... _J, _R, _H, _QDD) \
 *      harness.c <generated>/nsctrl_<id>.c -lm
 *
 * where scenario.h is `nsctrl.export.c_header(scenario)` (the numbers of one
 * scenario and the names of its generated functions, as for examples/control_loop.c).
 *
 * Usage: harness PERIODS REPEATS [profile]
 *
 * Timing mode: REPEATS times, (1) the closed loop over PERIODS periods as in
 * nsctrl's C loop (sensors, controller, `substeps` RK4 steps, state copy), timed
 * per chunk of CHUNK periods; the controller's inputs (t, q, dq, s) are kept;
 * (2) the controller alone, replayed over the kept inputs, timed per chunk; (3) the
 * plant alone (one RK4 step per period with the kept torques), timed per chunk.
 * (4) the forward dynamics alone (the RK4 evaluates it 4 times per step); (5) libm's
 * sin + cos of an angle; (6) the scalar floating-point rate of the machine (for the
 * arithmetic bound of a generated function: its operation count / this rate).
 * Reading the clock once per chunk of CHUNK calls keeps its cost (~20 ns) out of the
 * per-call figures; the closed loop timed is the one without the copies that keep
 * the inputs (those are kept in one untimed run first). Prints `key value` lines: medians over all chunks (ns per
 * call or period), the chunk count and the final state (a checksum that also keeps
 * the compiler from dropping any work).
 *
 * Profile mode (for valgrind --tool=callgrind): the closed loop over PERIODS
 * periods once, then each generated function of interest called PERIODS times
 * through its exported symbol, so that callgrind's inclusive count of a symbol
 * divided by its call count is its instructions per call.
 */
#define _POSIX_C_SOURCE 199309L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include NSCTRL_SCENARIO
#include NSCTRL_GENERATED_H
#include "nsctrl_timing.h"  /* nsctrl/csrc: clock, median, work-array check */

#define CHUNK 1000
#define MAX_ARG 32
#define MAX_RES 16
#define MAX_IW 256
#define MAX_W 8192


static casadi_int iw[MAX_IW];
static casadi_real w[MAX_W];

static casadi_real t;
static casadi_real q_m[NSCTRL_N], dq_m[NSCTRL_N];
static casadi_real s[NSCTRL_NS], s_next[NSCTRL_NS];
static casadi_real tau[NSCTRL_N], y[NSCTRL_NY];
static casadi_real q[NSCTRL_N], dq[NSCTRL_N], q_next[NSCTRL_N], dq_next[NSCTRL_N];
static casadi_real h = NSCTRL_TS / NSCTRL_SUBSTEPS;
static casadi_real s0[NSCTRL_NS];

static const casadi_real *init_arg[MAX_ARG] = {q_m, dq_m, nsctrl_p, nsctrl_c};
static casadi_real *init_res[MAX_RES] = {s0};
static const casadi_real *step_arg[MAX_ARG] = {&t, q_m, dq_m, s, nsctrl_r, nsctrl_p, nsctrl_c};
static casadi_real *step_res[MAX_RES] = {tau, s_next, y};
static const casadi_real *plant_arg[MAX_ARG] = {q, dq, tau, &h, nsctrl_p};
static casadi_real *plant_res[MAX_RES] = {q_next, dq_next};

static void read_sensors(void) {
  for (int i = 0; i < NSCTRL_N; ++i) {
    double quantum = nsctrl_quantum[i];
    q_m[i] = quantum > 0 ? quantum * nearbyint(q[i] / quantum) : q[i];
    dq_m[i] = dq[i];
  }
}

/* The kept controller inputs and plant torques of one closed-loop run. */
static double *keep_q, *keep_dq, *keep_tau, *keep_qp, *keep_dqp;

static void reset(void) {
  memcpy(q, nsctrl_q0, sizeof q);
  memcpy(dq, nsctrl_dq0, sizeof dq);
  memcpy(s, s0, sizeof s);
}

/* The closed loop over `periods` periods; per-chunk ns per period into out. With
 * `keep`, the inputs of every call are kept (an untimed run: the copies would add to
 * the time). */
static long closed_loop(long periods, double *out, int keep) {
  long n_out = 0;
  reset();
  double t0 = nsctrl_now();
  for (long k = 0; k < periods; ++k) {
    t = (double)k * NSCTRL_TS;
    read_sensors();
    if (keep) {
      memcpy(keep_q + k * NSCTRL_N, q_m, sizeof q_m);
      memcpy(keep_dq + k * NSCTRL_N, dq_m, sizeof dq_m);
      memcpy(keep_qp + k * NSCTRL_N, q, sizeof q);
      memcpy(keep_dqp + k * NSCTRL_N, dq, sizeof dq);
    }
    NSCTRL_STEP(step_arg, step_res, iw, w, 0);
    if (keep) memcpy(keep_tau + k * NSCTRL_N, tau, sizeof tau);
    for (int j = 0; j < NSCTRL_SUBSTEPS; ++j) {
      NSCTRL_PLANT(plant_arg, plant_res, iw, w, 0);
      memcpy(q, q_next, sizeof q);
      memcpy(dq, dq_next, sizeof dq);
    }
    memcpy(s, s_next, sizeof s);
    if ((k + 1) % CHUNK == 0) {
      double t1 = nsctrl_now();
      out[n_out++] = 1e9 * (t1 - t0) / CHUNK;
      t0 = t1;
    }
  }
  return n_out;
}

/* The controller alone over the kept inputs (its state evolving as in the loop). */
static long controller_alone(long periods, double *out) {
  long n_out = 0;
  memcpy(s, s0, sizeof s);
  double t0 = nsctrl_now();
  for (long k = 0; k < periods; ++k) {
    t = (double)k * NSCTRL_TS;
    memcpy(q_m, keep_q + k * NSCTRL_N, sizeof q_m);
    memcpy(dq_m, keep_dq + k * NSCTRL_N, sizeof dq_m);
    NSCTRL_STEP(step_arg, step_res, iw, w, 0);
    memcpy(s, s_next, sizeof s);
    if ((k + 1) % CHUNK == 0) {
      double t1 = nsctrl_now();
      out[n_out++] = 1e9 * (t1 - t0) / CHUNK;
      t0 = t1;
    }
  }
  return n_out;
}

/* The plant alone: one RK4 step per period from the kept states with the kept torques. */
static long plant_alone(long periods, double *out) {
  long n_out = 0;
  double t0 = nsctrl_now();
  for (long k = 0; k < periods; ++k) {
    memcpy(q, keep_qp + k * NSCTRL_N, sizeof q);
    memcpy(dq, keep_dqp + k * NSCTRL_N, sizeof dq);
    memcpy(tau, keep_tau + k * NSCTRL_N, sizeof tau);
    NSCTRL_PLANT(plant_arg, plant_res, iw, w, 0);
    if ((k + 1) % CHUNK == 0) {
      double t1 = nsctrl_now();
      out[n_out++] = 1e9 * (t1 - t0) / CHUNK;
      t0 = t1;
    }
  }
  return n_out;
}

/* Forward dynamics alone (the plant's RK4 evaluates it 4 times per step). */
static long qdd_alone(long periods, double *out) {
  long n_out = 0;
  double qdd[NSCTRL_N];
  const casadi_real *a[MAX_ARG] = {q, dq, tau, nsctrl_p};
  casadi_real *r[MAX_RES] = {qdd};
  double t0 = nsctrl_now();
  for (long k = 0; k < periods; ++k) {
    memcpy(q, keep_qp + k * NSCTRL_N, sizeof q);
    memcpy(dq, keep_dqp + k * NSCTRL_N, sizeof dq);
    memcpy(tau, keep_tau + k * NSCTRL_N, sizeof tau);
    NSCTRL_QDD(a, r, iw, w, 0);
    if ((k + 1) % CHUNK == 0) {
      double t1 = nsctrl_now();
      out[n_out++] = 1e9 * (t1 - t0) / CHUNK;
      t0 = t1;
    }
  }
  return n_out;
}

/* libm's sin and cos of one joint angle (the compiler merges the pair into sincos, as
 * in the generated code); ns per pair, median of chunks. */
static volatile double sink;
static double sincos_ns(long periods) {
  long n = periods / CHUNK, m = 0;
  double *v = malloc(sizeof(double) * (n > 0 ? n : 1)), acc = 0;
  for (long c = 0; c < n; ++c) {
    double t0 = nsctrl_now();
    for (long k = c * CHUNK; k < (c + 1) * CHUNK; ++k) {
      double x = keep_qp[k * NSCTRL_N];
      acc += sin(x) * cos(x);
    }
    v[m++] = 1e9 * (nsctrl_now() - t0) / CHUNK;
  }
  sink = acc;
  double r = nsctrl_median(v, m);
  free(v);
  return r;
}

/* The machine's peak rate of scalar floating-point operations for code like the
 * generated one (SSE2 scalar multiplies and adds, no FMA contraction at -std=c99): 6
 * independent multiply chains interleaved with 6 independent add chains, so that
 * neither latency nor a single port limits it; operations per ns, best of 5. Dividing
 * a function's operation count by it gives the arithmetic bound of its time. */
#if defined(__GNUC__) && !defined(__clang__)
#define NO_VECTORIZE __attribute__((optimize("no-tree-vectorize")))
#else
#define NO_VECTORIZE
#endif
NO_VECTORIZE static double fp_rate(void) {
  double x0 = 1, x1 = 1, x2 = 1, x3 = 1, x4 = 1, x5 = 1;
  double y0 = 1, y1 = 2, y2 = 3, y3 = 4, y4 = 5, y5 = 6;
  double a = 0.9999999, b = 1e-9, best = 0;
  const long iters = 4000000;
  for (int rep = 0; rep < 5; ++rep) {
    double t0 = nsctrl_now();
#if defined(__clang__)
#pragma clang loop vectorize(disable) interleave(disable)
#endif
    for (long i = 0; i < iters; ++i) {
      x0 *= a; y0 += b; x1 *= a; y1 += b; x2 *= a; y2 += b;
      x3 *= a; y3 += b; x4 *= a; y4 += b; x5 *= a; y5 += b;
    }
    double rate = 12.0 * iters / (1e9 * (nsctrl_now() - t0));
    if (rate > best) best = rate;
  }
  sink = x0 + x1 + x2 + x3 + x4 + x5 + y0 + y1 + y2 + y3 + y4 + y5;
  return best;
}

/* Profile mode: each model function of interest called `periods` times by its exported
 * name (NSCTRL_FK, NSCTRL_J, NSCTRL_R, NSCTRL_H, NSCTRL_QDD: given with -D by the suite,
 * e.g. -DNSCTRL_FK=nsctrl_planar4_45c197bb950e_fk), at the states of the closed loop. */
#ifndef NSCTRL_FK
#error "define NSCTRL_FK, NSCTRL_J, NSCTRL_R, NSCTRL_H and NSCTRL_QDD (see profile())"
#endif
static void profile(long periods) {
  /* room for any task: fk has 2 (planar) or 3 rows, J 2 or 6 */
  double x2[3], J2n[6 * NSCTRL_N], R[NSCTRL_N * NSCTRL_N], hv[NSCTRL_N], qdd[NSCTRL_N];
  const casadi_real *a_q[MAX_ARG] = {q, nsctrl_p};
  const casadi_real *a_qdq[MAX_ARG] = {q, dq, nsctrl_p};
  const casadi_real *a_qdd[MAX_ARG] = {q, dq, tau, nsctrl_p};
  casadi_real *r_x[MAX_RES] = {x2}, *r_J[MAX_RES] = {J2n}, *r_R[MAX_RES] = {R};
  casadi_real *r_h[MAX_RES] = {hv}, *r_qdd[MAX_RES] = {qdd};
  double acc = 0;
  for (long k = 0; k < periods; ++k) {
    memcpy(q, keep_qp + k * NSCTRL_N, sizeof q);
    memcpy(dq, keep_dqp + k * NSCTRL_N, sizeof dq);
    memcpy(tau, keep_tau + k * NSCTRL_N, sizeof tau);
    NSCTRL_FK(a_q, r_x, iw, w, 0);
    NSCTRL_J(a_q, r_J, iw, w, 0);
    NSCTRL_R(a_q, r_R, iw, w, 0);
    NSCTRL_H(a_qdq, r_h, iw, w, 0);
    NSCTRL_QDD(a_qdd, r_qdd, iw, w, 0);
    acc += x2[0] + J2n[0] + R[0] + hv[0] + qdd[0];
  }
  printf("profile_checksum %.17g\n", acc);
}

int main(int argc, char **argv) {
  long periods = argc > 1 ? atol(argv[1]) : 20000;
  int repeats = argc > 2 ? atoi(argv[2]) : 5;
  int prof = argc > 3 && strcmp(argv[3], "profile") == 0;
  if (periods < CHUNK || repeats < 1) {
    fprintf(stderr, "usage: harness PERIODS>=%d REPEATS>=1 [profile]\n", CHUNK);
    return 2;
  }
  if (nsctrl_check_work("harness", NSCTRL_STR(NSCTRL_INIT), NSCTRL_INIT_WORK, MAX_ARG, MAX_RES, MAX_IW, MAX_W) || nsctrl_check_work("harness", NSCTRL_STR(NSCTRL_STEP), NSCTRL_STEP_WORK, MAX_ARG, MAX_RES, MAX_IW, MAX_W) ||
      nsctrl_check_work("harness", NSCTRL_STR(NSCTRL_PLANT), NSCTRL_PLANT_WORK, MAX_ARG, MAX_RES, MAX_IW, MAX_W))
    return 1;
  keep_q = malloc(sizeof(double) * NSCTRL_N * periods);
  keep_dq = malloc(sizeof(double) * NSCTRL_N * periods);
  keep_tau = malloc(sizeof(double) * NSCTRL_N * periods);
  keep_qp = malloc(sizeof(double) * NSCTRL_N * periods);
  keep_dqp = malloc(sizeof(double) * NSCTRL_N * periods);
  long n_chunks = periods / CHUNK * repeats;
  double *c_loop = malloc(sizeof(double) * n_chunks), *c_ctrl = malloc(sizeof(double) * n_chunks);
  double *c_plant = malloc(sizeof(double) * n_chunks);
  if (!keep_q || !keep_dq || !keep_tau || !keep_qp || !keep_dqp || !c_loop || !c_ctrl || !c_plant) {
    fprintf(stderr, "harness: out of memory\n");
    return 1;
  }
  memcpy(q, nsctrl_q0, sizeof q);
  memcpy(dq, nsctrl_dq0, sizeof dq);
  read_sensors();
  if (NSCTRL_INIT(init_arg, init_res, iw, w, 0)) {
    fprintf(stderr, "harness: init failed\n");
    return 1;
  }
  closed_loop(periods, c_loop, 1); /* untimed: keeps the inputs of every call */
  if (prof) {
    profile(periods);
    printf("final_q0 %.17g\n", q[0]);
    return 0;
  }
  long nl = 0, nc = 0, np_ = 0, nq = 0;
  double *c_qdd = malloc(sizeof(double) * n_chunks);
  if (!c_qdd) return 1;
  for (int r = 0; r < repeats; ++r) {
    nl += closed_loop(periods, c_loop + nl, 0);
    nc += controller_alone(periods, c_ctrl + nc);
    np_ += plant_alone(periods, c_plant + np_);
    nq += qdd_alone(periods, c_qdd + nq);
  }
  double qf = keep_qp[(periods - 1) * NSCTRL_N];
  if (!isfinite(qf)) {
    fprintf(stderr, "harness: the closed loop diverged\n");
    return 1;
  }
  printf("periods %ld\nrepeats %d\nchunk %d\nchunks %ld\n", periods, repeats, CHUNK, nl);
  printf("loop_ns %.3f\n", nsctrl_median(c_loop, nl));
  printf("controller_ns %.3f\n", nsctrl_median(c_ctrl, nc));
  printf("plant_ns %.3f\n", nsctrl_median(c_plant, np_) * NSCTRL_SUBSTEPS);
  printf("qdd_ns %.3f\n", nsctrl_median(c_qdd, nq));
  printf("sincos_ns %.3f\n", sincos_ns(periods));
  printf("fp_ops_per_ns %.3f\n", fp_rate());
  printf("final_q0 %.17g\nfinal_s0 %.17g\n", qf, s[0]);
  return 0;
}
