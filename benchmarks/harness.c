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
 * Timing mode: the closed loop over PERIODS periods once, untimed, keeping the inputs of
 * every call; then REPEATS rounds, each timing chunk by chunk (CHUNK periods a chunk),
 * in turn for each chunk: (1) the closed loop as in nsctrl's C loop (sensors, controller,
 * `substeps` RK4 steps, state copy) from the start, continuing chunk after chunk; (2) the
 * controller alone, replayed over the kept inputs (t, q, dq), its own state evolving as
 * in the loop; (3) the plant alone (one RK4 step per period from the kept states with
 * the kept torques); (4) the forward dynamics alone (the RK4 evaluates it 4 times per
 * step). Then (5) libm's sin + cos of an angle; (6) the scalar floating-point rate of the
 * machine (for the arithmetic bound of a generated function: its operation count / this
 * rate). Every figure is CPU time of the thread (CLOCK_THREAD_CPUTIME_ID, nsctrl_cpu_now):
 * time the program waits for a core on a loaded machine is not counted; and the four
 * measurements' chunks alternate, so a stretch of slower running (the other core's jobs
 * sharing the caches, which CPU time still counts) falls on each of them alike and on a
 * few of its chunks, which the median leaves out. Reading the clock once per chunk keeps
 * its cost (clock_read_ns, printed: a system call, about 1 us measured on a 2-core VM) out
 * of the per-call figures (it adds clock_read_ns / CHUNK to each). Prints `key value`
 * lines: for (1)-(4) the median over all chunks of all rounds (`loop_ns`, ...) and the
 * fastest chunk (`loop_best_ns`, ...: on a loaded machine the chunks fall in a fast and a
 * slow mode, the slow one up to twice as long; the fastest is the code's own cost, as
 * benchmarks/law_variants.py's best chunk), ns per call or period; the chunk count, the
 * clock's cost and the final state (a checksum that also keeps the compiler from dropping
 * any work).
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

/* The closed loop over `periods` periods from the start, keeping the inputs of every call
 * (untimed: the copies would add to the time). */
static void keep_run(long periods) {
  reset();
  for (long k = 0; k < periods; ++k) {
    t = (double)k * NSCTRL_TS;
    read_sensors();
    memcpy(keep_q + k * NSCTRL_N, q_m, sizeof q_m);
    memcpy(keep_dq + k * NSCTRL_N, dq_m, sizeof dq_m);
    memcpy(keep_qp + k * NSCTRL_N, q, sizeof q);
    memcpy(keep_dqp + k * NSCTRL_N, dq, sizeof dq);
    NSCTRL_STEP(step_arg, step_res, iw, w, 0);
    memcpy(keep_tau + k * NSCTRL_N, tau, sizeof tau);
    for (int j = 0; j < NSCTRL_SUBSTEPS; ++j) {
      NSCTRL_PLANT(plant_arg, plant_res, iw, w, 0);
      memcpy(q, q_next, sizeof q);
      memcpy(dq, dq_next, sizeof dq);
    }
    memcpy(s, s_next, sizeof s);
  }
}

/* Chunk c (periods c CHUNK .. (c + 1) CHUNK - 1) of the closed loop, continuing from the
 * state the previous chunk left (reset() before chunk 0); ns per period. */
static double loop_chunk(long c) {
  double t0 = nsctrl_cpu_now();
  for (long k = c * CHUNK; k < (c + 1) * CHUNK; ++k) {
    t = (double)k * NSCTRL_TS;
    read_sensors();
    NSCTRL_STEP(step_arg, step_res, iw, w, 0);
    for (int j = 0; j < NSCTRL_SUBSTEPS; ++j) {
      NSCTRL_PLANT(plant_arg, plant_res, iw, w, 0);
      memcpy(q, q_next, sizeof q);
      memcpy(dq, dq_next, sizeof dq);
    }
    memcpy(s, s_next, sizeof s);
  }
  return 1e9 * (nsctrl_cpu_now() - t0) / CHUNK;
}

/* The controller alone, chunk c of the kept inputs, its own state sa evolving as in the
 * loop (sa = s0 before chunk 0); ns per call. */
static casadi_real ta, qa[NSCTRL_N], dqa[NSCTRL_N], sa[NSCTRL_NS], sa_next[NSCTRL_NS];
static casadi_real taua[NSCTRL_N], ya[NSCTRL_NY];
static const casadi_real *alone_arg[MAX_ARG] = {&ta, qa, dqa, sa, nsctrl_r, nsctrl_p, nsctrl_c};
static casadi_real *alone_res[MAX_RES] = {taua, sa_next, ya};

static double controller_chunk(long c) {
  double t0 = nsctrl_cpu_now();
  for (long k = c * CHUNK; k < (c + 1) * CHUNK; ++k) {
    ta = (double)k * NSCTRL_TS;
    memcpy(qa, keep_q + k * NSCTRL_N, sizeof qa);
    memcpy(dqa, keep_dq + k * NSCTRL_N, sizeof dqa);
    NSCTRL_STEP(alone_arg, alone_res, iw, w, 0);
    memcpy(sa, sa_next, sizeof sa);
  }
  return 1e9 * (nsctrl_cpu_now() - t0) / CHUNK;
}

/* The plant alone, chunk c: one RK4 step per period from the kept states with the kept
 * torques; ns per step. */
static casadi_real qp[NSCTRL_N], dqp[NSCTRL_N], taup[NSCTRL_N], qp_next[NSCTRL_N], dqp_next[NSCTRL_N];
static const casadi_real *plant_alone_arg[MAX_ARG] = {qp, dqp, taup, &h, nsctrl_p};
static casadi_real *plant_alone_res[MAX_RES] = {qp_next, dqp_next};

/* The kept plant state and torque of period k into qp, dqp, taup. */
static void kept_plant(long k) {
  memcpy(qp, keep_qp + k * NSCTRL_N, sizeof qp);
  memcpy(dqp, keep_dqp + k * NSCTRL_N, sizeof dqp);
  memcpy(taup, keep_tau + k * NSCTRL_N, sizeof taup);
}

static double plant_chunk(long c) {
  double t0 = nsctrl_cpu_now();
  for (long k = c * CHUNK; k < (c + 1) * CHUNK; ++k) {
    kept_plant(k);
    NSCTRL_PLANT(plant_alone_arg, plant_alone_res, iw, w, 0);
  }
  return 1e9 * (nsctrl_cpu_now() - t0) / CHUNK;
}

/* Forward dynamics alone, chunk c, at the kept states (the RK4 evaluates it 4 times per
 * step); ns per call. */
static double qdd_chunk(long c) {
  double qdd[NSCTRL_N];
  const casadi_real *a[MAX_ARG] = {qp, dqp, taup, nsctrl_p};
  casadi_real *r[MAX_RES] = {qdd};
  double t0 = nsctrl_cpu_now();
  for (long k = c * CHUNK; k < (c + 1) * CHUNK; ++k) {
    kept_plant(k);
    NSCTRL_QDD(a, r, iw, w, 0);
  }
  return 1e9 * (nsctrl_cpu_now() - t0) / CHUNK;
}

/* libm's sin and cos of one joint angle (the compiler merges the pair into sincos, as
 * in the generated code); ns per pair, median of chunks, each the chunk's CHUNK angles 10
 * times (a pair takes some 20 ns: the clock's reading stays below 1 % of a chunk). */
static volatile double sink;
static double sincos_ns(long periods) {
  long n = periods / CHUNK, m = 0;
  double *v = malloc(sizeof(double) * (n > 0 ? n : 1)), acc = 0;
  for (long c = 0; c < n; ++c) {
    double t0 = nsctrl_cpu_now();
    for (int rep = 0; rep < 10; ++rep)
      for (long k = c * CHUNK; k < (c + 1) * CHUNK; ++k) {
        double x = keep_qp[k * NSCTRL_N] + 1e-9 * rep;
        acc += sin(x) * cos(x);
      }
    v[m++] = 1e9 * (nsctrl_cpu_now() - t0) / (10 * CHUNK);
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
    double t0 = nsctrl_cpu_now();
#if defined(__clang__)
#pragma clang loop vectorize(disable) interleave(disable)
#endif
    for (long i = 0; i < iters; ++i) {
      x0 *= a; y0 += b; x1 *= a; y1 += b; x2 *= a; y2 += b;
      x3 *= a; y3 += b; x4 *= a; y4 += b; x5 *= a; y5 += b;
    }
    double rate = 12.0 * iters / (1e9 * (nsctrl_cpu_now() - t0));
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
  keep_run(periods); /* untimed: keeps the inputs of every call */
  if (prof) {
    profile(periods);
    printf("final_q0 %.17g\n", q[0]);
    return 0;
  }
  long nl = 0, nc = 0, np_ = 0, nq = 0;
  double *c_qdd = malloc(sizeof(double) * n_chunks);
  if (!c_qdd) return 1;
  for (int r = 0; r < repeats; ++r) {
    reset();
    memcpy(sa, s0, sizeof sa);
    for (long c = 0; c < periods / CHUNK; ++c) { /* the four, chunk by chunk in turn */
      c_loop[nl++] = loop_chunk(c);
      c_ctrl[nc++] = controller_chunk(c);
      c_plant[np_++] = plant_chunk(c);
      c_qdd[nq++] = qdd_chunk(c);
    }
  }
  double qf = keep_qp[(periods - 1) * NSCTRL_N];
  if (!isfinite(qf)) {
    fprintf(stderr, "harness: the closed loop diverged\n");
    return 1;
  }
  printf("periods %ld\nrepeats %d\nchunk %d\nchunks %ld\n", periods, repeats, CHUNK, nl);
  nsctrl_print_chunks("loop", c_loop, nl, 1.0);
  nsctrl_print_chunks("controller", c_ctrl, nc, 1.0);
  nsctrl_print_chunks("plant", c_plant, np_, NSCTRL_SUBSTEPS);
  nsctrl_print_chunks("qdd", c_qdd, nq, 1.0);
  printf("sincos_ns %.3f\n", sincos_ns(periods));
  printf("fp_ops_per_ns %.3f\n", fp_rate());
  printf("clock_read_ns %.3f\n", nsctrl_cpu_clock_ns());
  printf("final_q0 %.17g\nfinal_s0 %.17g\n", qf, s[0]);
  return 0;
}
