/* The generated null-space controller in a plain C control loop.
 *
 *   make -C examples run        (see examples/README.md)
 *
 * The scenario's numbers (p, c, q(0), Ts, ...) come from the header written by
 * `python -m nsctrl.export` (NSCTRL_SCENARIO, default "paper_pid.h"); the
 * controller and the plant are the CasADi-generated functions of
 * generated/nsctrl_n<n>.c. The plant is simulated here: one RK4 step of the
 * arm's dynamics (1) per period with tau held, as nsctrl.simulation does, so the
 * run reproduces `simulate(load_scenario(...))`. On hardware, the places marked
 * HARDWARE become the sensor read and the actuator write, and the loop waits
 * for the period's timer (e.g. clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME)).
 *
 * Nothing is allocated: the generated functions' work arrays are static, sized
 * by MAX_* and checked against the generated *_work functions at start.
 *
 * Output: stdout, CSV every PRINT_EVERY periods: t, x1, x2 (end effector, m),
 * q1..qn (rad); stderr, the final errors and the time per period.
 */
#define _POSIX_C_SOURCE 199309L /* clock_gettime */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#ifndef NSCTRL_SCENARIO
#define NSCTRL_SCENARIO "paper_pid.h"
#endif
#include NSCTRL_SCENARIO   /* the exported scenario: NSCTRL_* and nsctrl_p, nsctrl_c, ... */
#include NSCTRL_GENERATED_H /* "nsctrl_n<n>.h": the generated functions */
#include "nsctrl_timing.h"  /* nsctrl/csrc: clock, median, work-array check */

#define PRINT_EVERY 1000 /* periods between CSV rows */
#define CHUNK 1000       /* periods per timing chunk */
#define N_CHUNKS (NSCTRL_N_PERIODS / CHUNK + 1)

/* Work arrays shared by the generated functions (they are called one at a time). */
#define MAX_ARG 64 /* a function calling another needs room for its callee's pointers too */
#define MAX_RES 32
#define MAX_IW 64
#define MAX_W 1024
static casadi_int iw[MAX_IW];
static casadi_real w[MAX_W];

/* Signals. The controller's inputs and outputs are fixed buffers, so the
 * argument lists below are set once and every period is one call. */
static casadi_real t;                                  /* time of the sampling instant, s */
static casadi_real q_m[NSCTRL_N], dq_m[NSCTRL_N];      /* measurements: rad, rad/s */
static casadi_real s[NSCTRL_NS], s_next[NSCTRL_NS];    /* controller state (docs/controller.md) */
static casadi_real tau[NSCTRL_N];                      /* joint torque command, N m */
static casadi_real y[NSCTRL_NY];                       /* diagnostics: x, xd, q_cmd, ... */
static casadi_real q[NSCTRL_N], dq[NSCTRL_N];          /* simulated plant */
static casadi_real q_next[NSCTRL_N], dq_next[NSCTRL_N];
static casadi_real h = NSCTRL_TS / NSCTRL_SUBSTEPS;    /* plant step, s */

static const casadi_real *init_arg[MAX_ARG] = {q_m, dq_m, nsctrl_p, nsctrl_c};
static casadi_real *init_res[MAX_RES] = {s};
static const casadi_real *step_arg[MAX_ARG] = {&t, q_m, dq_m, s, nsctrl_r, nsctrl_p, nsctrl_c};
static casadi_real *step_res[MAX_RES] = {tau, s_next, y};
static const casadi_real *plant_arg[MAX_ARG] = {q, dq, tau, &h, nsctrl_p};
static casadi_real *plant_res[MAX_RES] = {q_next, dq_next};

static double chunk_ctrl[N_CHUNKS], chunk_loop[N_CHUNKS]; /* s per period, per chunk */

#define CHECK_WORK(f) \
  nsctrl_check_work("control_loop", NSCTRL_STR(f), f, MAX_ARG, MAX_RES, MAX_IW, MAX_W)

/* Simulated sensors: the plant's q (encoder-quantised if the scenario says so) and dq. */
static void read_sensors(void) {
  for (int i = 0; i < NSCTRL_N; ++i) {
    double quantum = nsctrl_quantum[i];
    q_m[i] = quantum > 0 ? quantum * nearbyint(q[i] / quantum) : q[i];
    dq_m[i] = dq[i];
  }
}

static void print_row(void) {
  printf("%.10g,%.12g,%.12g", t, y[NSCTRL_Y_X], y[NSCTRL_Y_X + 1]);
  for (int i = 0; i < NSCTRL_N; ++i) printf(",%.12g", q_m[i]);
  printf("\n");
}

int main(void) {
  if (sizeof(casadi_real) != sizeof(double)) {
    fprintf(stderr, "control_loop: casadi_real must be double (the exported header's type)\n");
    return 1;
  }
  if (CHECK_WORK(NSCTRL_INIT_WORK) || CHECK_WORK(NSCTRL_STEP_WORK) || CHECK_WORK(NSCTRL_PLANT_WORK))
    return 1;

  memcpy(q, nsctrl_q0, sizeof q);
  memcpy(dq, nsctrl_dq0, sizeof dq);
  read_sensors();
  if (NSCTRL_INIT(init_arg, init_res, iw, w, 0)) { /* the rest-consistent state at t = 0 */
    fprintf(stderr, "control_loop: " NSCTRL_STR(NSCTRL_INIT) " failed\n");
    return 1;
  }

  printf("t,x1,x2");
  for (int i = 0; i < NSCTRL_N; ++i) printf(",q%d", i + 1);
  printf("\n");

  double ctrl_sum = 0, loop_sum = 0;
  int n_chunks = 0;
  for (long k = 0;; ++k) {
    /* HARDWARE: wait here for the timer tick of instant k. */
    t = (double)k * NSCTRL_TS;
    read_sensors(); /* HARDWARE: read the encoders and velocities into q_m, dq_m. */
    double t0 = nsctrl_now();
    if (NSCTRL_STEP(step_arg, step_res, iw, w, 0)) {
      fprintf(stderr, "control_loop: " NSCTRL_STR(NSCTRL_STEP) " failed at k = %ld\n", k);
      return 1;
    }
    double t1 = nsctrl_now();
    if (k < NSCTRL_N_PERIODS) {
      /* HARDWARE: write tau to the drives. Here: the plant over one period, tau held. */
      for (int j = 0; j < NSCTRL_SUBSTEPS; ++j) {
        NSCTRL_PLANT(plant_arg, plant_res, iw, w, 0);
        memcpy(q, q_next, sizeof q);
        memcpy(dq, dq_next, sizeof dq);
      }
    }
    double t2 = nsctrl_now();

    if (k % PRINT_EVERY == 0 || k == NSCTRL_N_PERIODS) print_row();
    if (k == NSCTRL_N_PERIODS) break; /* the final instant: measured, not actuated */
    memcpy(s, s_next, sizeof s);
    ctrl_sum += t1 - t0;
    loop_sum += t2 - t0;
    if ((k + 1) % CHUNK == 0) {
      chunk_ctrl[n_chunks] = ctrl_sum / CHUNK;
      chunk_loop[n_chunks++] = loop_sum / CHUNK;
      ctrl_sum = loop_sum = 0;
    }
  }

  /* Final errors, from the last step's diagnostics y (x = f(q), q_cmd) and c (x_cmd). */
  const double *x = y + NSCTRL_Y_X, *x_cmd = nsctrl_r + NSCTRL_R_X_CMD, *q_cmd = y + NSCTRL_Y_Q_CMD;
  fprintf(stderr, "final_t = %.17g s\n", t);
  fprintf(stderr, "final_x = %.17g, %.17g m\n", x[0], x[1]);
  fprintf(stderr, "final_q =");
  for (int i = 0; i < NSCTRL_N; ++i) fprintf(stderr, "%s %.17g", i ? "," : "", q_m[i]);
  fprintf(stderr, " rad (measured)\n");
  fprintf(stderr, "final_x_error = %.17g m (|x - x_cmd|)\n", hypot(x[0] - x_cmd[0], x[1] - x_cmd[1]));
  for (int j = 0; j < NSCTRL_N_TRACKED; ++j) {
    int i = nsctrl_tracked[j];
    fprintf(stderr, "final_q%d_error = %.17g rad (q%d_cmd - q%d)\n", i + 1, q_cmd[i] - q_m[i],
            i + 1, i + 1);
  }
  if (n_chunks > 0)
    fprintf(stderr, "time_per_period = %.3f us controller, %.3f us controller + plant "
            "(median over %d chunks of %d periods)\n", 1e6 * nsctrl_median(chunk_ctrl, n_chunks),
            1e6 * nsctrl_median(chunk_loop, n_chunks), n_chunks, CHUNK);
  if (!isfinite(x[0]) || !isfinite(x[1])) {
    fprintf(stderr, "control_loop: the loop diverged\n");
    return 1;
  }
  return 0;
}
