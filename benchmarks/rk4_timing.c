/* C timing loop of one robot model's generated RK4 step and forward dynamics, no Python.
 *
 * Built by `python -m benchmarks` (benchmarks/__main__.py) into a temporary directory
 * with the harness's flags (-O3 -fno-math-errno -std=c99 $NSCTRL_CFLAGS):
 *
 *   cc -O3 -fno-math-errno -std=c99 -I<tmp> -I<model dir> -DNSCTRL_INPUTS='"inputs.h"' \
 *      rk4_timing.c <model dir>/nsctrl_<id>.c -lm
 *
 * where inputs.h, written by the suite from the model's manifest, defines
 * NSCTRL_GENERATED_H (the model's header), NSCTRL_N, the function names NSCTRL_RK4 and
 * NSCTRL_QDD (with their _work functions NSCTRL_RK4_WORK, NSCTRL_QDD_WORK), the
 * argument lists NSCTRL_RK4_ARG / NSCTRL_QDD_ARG in the manifest's order (of the names
 * q, dq, tau, dt, p below), and the arrays nsctrl_p (the robot's parameter vector) and
 * nsctrl_q0.
 *
 * Usage: rk4_timing STEPS REPEATS
 *
 * REPEATS times: STEPS RK4 steps of length NSCTRL_DT from (q0, 0) with zero torque, each
 * step starting from the previous one's result (as MuJoCo's rollout of the bare arm),
 * timed per chunk of CHUNK steps; then the forward dynamics alone at the states visited.
 * Timed by the thread's CPU clock (CLOCK_THREAD_CPUTIME_ID, nsctrl_cpu_now: waiting for a
 * core on a loaded machine is not counted); reading it once per chunk keeps its cost
 * (clock_read_ns, printed) out of the per-call figures. Prints `key value` lines: the
 * median over all chunks and the fastest chunk (`rk4_ns`, `rk4_best_ns`, ...; ns per call),
 * the clock's cost and the final state (a checksum that also keeps the compiler from
 * dropping any work).
 */
#define _POSIX_C_SOURCE 199309L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include NSCTRL_INPUTS
#include NSCTRL_GENERATED_H
#include "nsctrl_timing.h"  /* nsctrl/csrc: clock, median, work-array check */

#define CHUNK 1000

static casadi_real q[NSCTRL_N], dq[NSCTRL_N], tau[NSCTRL_N], q_next[NSCTRL_N], dq_next[NSCTRL_N];
static casadi_real qdd[NSCTRL_N];
static casadi_real dt = NSCTRL_DT;
static const casadi_real *const p = nsctrl_p;

/* Work arrays of the size a generated function asks for. */
static int work(nsctrl_work_fn *f, const casadi_real ***arg, casadi_real ***res, casadi_int **iw, casadi_real **w) {
  casadi_int n_arg, n_res, n_iw, n_w;
  if (f(&n_arg, &n_res, &n_iw, &n_w)) return 1;
  *arg = calloc((size_t)n_arg + 1, sizeof **arg);
  *res = calloc((size_t)n_res + 1, sizeof **res);
  *iw = calloc((size_t)n_iw + 1, sizeof **iw);
  *w = calloc((size_t)n_w + 1, sizeof **w);
  return !*arg || !*res || !*iw || !*w;
}

int main(int argc, char **argv) {
  long steps = argc > 1 ? atol(argv[1]) : 20000;
  int repeats = argc > 2 ? atoi(argv[2]) : 3;
  if (steps < CHUNK || repeats < 1) {
    fprintf(stderr, "usage: rk4_timing STEPS>=%d REPEATS>=1\n", CHUNK);
    return 2;
  }
  const casadi_real **a_rk4, **a_qdd;
  casadi_real **r_rk4, **r_qdd, *w_rk4, *w_qdd;
  casadi_int *iw_rk4, *iw_qdd;
  if (work(NSCTRL_RK4_WORK, &a_rk4, &r_rk4, &iw_rk4, &w_rk4) ||
      work(NSCTRL_QDD_WORK, &a_qdd, &r_qdd, &iw_qdd, &w_qdd)) {
    fprintf(stderr, "rk4_timing: no memory for the work arrays\n");
    return 1;
  }
  const casadi_real *rk4_in[] = NSCTRL_RK4_ARG, *qdd_in[] = NSCTRL_QDD_ARG;
  memcpy(a_rk4, rk4_in, sizeof rk4_in);
  memcpy(a_qdd, qdd_in, sizeof qdd_in);
  r_rk4[0] = q_next;
  r_rk4[1] = dq_next;
  r_qdd[0] = qdd;

  long n_chunks = steps / CHUNK * repeats, nr = 0, nq = 0;
  double *c_rk4 = malloc(sizeof(double) * n_chunks), *c_qdd = malloc(sizeof(double) * n_chunks);
  double *keep_q = malloc(sizeof(double) * NSCTRL_N * steps), *keep_dq = malloc(sizeof(double) * NSCTRL_N * steps);
  if (!c_rk4 || !c_qdd || !keep_q || !keep_dq) {
    fprintf(stderr, "rk4_timing: out of memory\n");
    return 1;
  }
  memset(tau, 0, sizeof tau);
  for (int r = 0; r < repeats; ++r) {
    memcpy(q, nsctrl_q0, sizeof q);
    memset(dq, 0, sizeof dq);
    double t0 = nsctrl_cpu_now();
    for (long k = 0; k < steps; ++k) {
      NSCTRL_RK4(a_rk4, r_rk4, iw_rk4, w_rk4, 0);
      memcpy(q, q_next, sizeof q);
      memcpy(dq, dq_next, sizeof dq);
      if ((k + 1) % CHUNK == 0) {
        double t1 = nsctrl_cpu_now();
        c_rk4[nr++] = 1e9 * (t1 - t0) / CHUNK;
        t0 = t1;
      }
    }
  }
  if (!isfinite(q[0]) || !isfinite(dq[0])) {
    fprintf(stderr, "rk4_timing: the state is not finite after %ld steps\n", steps);
    return 1;
  }
  double qf = q[0], dqf = dq[0];
  /* the states of one run, then the forward dynamics alone at them */
  memcpy(q, nsctrl_q0, sizeof q);
  memset(dq, 0, sizeof dq);
  for (long k = 0; k < steps; ++k) {
    memcpy(keep_q + k * NSCTRL_N, q, sizeof q);
    memcpy(keep_dq + k * NSCTRL_N, dq, sizeof dq);
    NSCTRL_RK4(a_rk4, r_rk4, iw_rk4, w_rk4, 0);
    memcpy(q, q_next, sizeof q);
    memcpy(dq, dq_next, sizeof dq);
  }
  double acc = 0;
  for (int r = 0; r < repeats; ++r) {
    double t0 = nsctrl_cpu_now();
    for (long k = 0; k < steps; ++k) {
      memcpy(q, keep_q + k * NSCTRL_N, sizeof q);
      memcpy(dq, keep_dq + k * NSCTRL_N, sizeof dq);
      NSCTRL_QDD(a_qdd, r_qdd, iw_qdd, w_qdd, 0);
      acc += qdd[0];
      if ((k + 1) % CHUNK == 0) {
        double t1 = nsctrl_cpu_now();
        c_qdd[nq++] = 1e9 * (t1 - t0) / CHUNK;
        t0 = t1;
      }
    }
  }
  printf("steps %ld\nrepeats %d\nchunk %d\nchunks %ld\n", steps, repeats, CHUNK, nr);
  nsctrl_print_chunks("rk4", c_rk4, nr, 1.0);
  nsctrl_print_chunks("qdd", c_qdd, nq, 1.0);
  printf("clock_read_ns %.3f\n", nsctrl_cpu_clock_ns());
  printf("final_q0 %.17g\nfinal_dq0 %.17g\nqdd_checksum %.17g\n", qf, dqf, acc);
  return 0;
}
