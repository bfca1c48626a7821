/* Timing helpers shared by the C programs that time the generated code:
 * benchmarks/harness.c, benchmarks/rk4_timing.c (by the thread's CPU clock) and
 * examples/control_loop.c (by the monotonic clock).
 *
 * Before including: _POSIX_C_SOURCE >= 199309L (clock_gettime) and the generated header
 * (casadi_int). All functions are static inline: a program uses what it needs.
 */
#ifndef NSCTRL_TIMING_H
#define NSCTRL_TIMING_H

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#define NSCTRL_STR_(x) #x
#define NSCTRL_STR(x) NSCTRL_STR_(x)

/* Seconds on the monotonic clock (wall time: examples/control_loop.c, whose loop would
 * wait for a timer tick). */
static inline double nsctrl_now(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* Seconds of CPU time of the calling thread (CLOCK_THREAD_CPUTIME_ID): the time the timed
 * code ran, without the time the thread waited for a core on a loaded machine (the
 * benchmark programs: benchmarks/harness.c, benchmarks/rk4_timing.c). */
static inline double nsctrl_cpu_now(void) {
  struct timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static inline int nsctrl_by_value(const void *a, const void *b) {
  double x = *(const double *)a, z = *(const double *)b;
  return (x > z) - (x < z);
}

/* The median of v[0..n) (sorts v in place); NAN for n <= 0. */
static inline double nsctrl_median(double *v, long n) {
  if (n <= 0) return NAN;
  qsort(v, (size_t)n, sizeof *v, nsctrl_by_value);
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

/* Print `<name>_ns <median>` and `<name>_best_ns <fastest>` of the chunk figures v[0..n)
 * (sorted in place), each times scale: the median, and the fastest chunk, which a stretch
 * of slower running on a loaded machine (caches shared with the other core's jobs, which
 * CPU time still counts) does not reach. */
static inline void nsctrl_print_chunks(const char *name, double *v, long n, double scale) {
  double m = nsctrl_median(v, n);
  printf("%s_ns %.3f\n%s_best_ns %.3f\n", name, m * scale, name, (n > 0 ? v[0] : NAN) * scale);
}

/* The cost of one reading of nsctrl_cpu_now, ns: the median of 21 chunks of 1000 readings
 * (a chunk of calls timed between two readings carries it once). */
static inline double nsctrl_cpu_clock_ns(void) {
  double v[21], sum = 0;
  for (int c = 0; c < 21; ++c) {
    double t0 = nsctrl_cpu_now(), t1 = t0;
    for (int i = 0; i < 1000; ++i) sum += (t1 = nsctrl_cpu_now());
    v[c] = 1e9 * (t1 - t0) / 1000;
  }
  volatile double keep = sum;
  (void)keep;
  return nsctrl_median(v, 21);
}

/* A generated function's _work: the sizes of its argument, result and work arrays. */
typedef int nsctrl_work_fn(casadi_int *, casadi_int *, casadi_int *, casadi_int *);

/* 0 if static work arrays of the given sizes are large enough for a generated function;
 * otherwise 1 and one line on stderr naming the program, the function and the sizes. */
static inline int nsctrl_check_work(const char *program, const char *name, nsctrl_work_fn *f,
                                    long max_arg, long max_res, long max_iw, long max_w) {
  casadi_int n_arg, n_res, n_iw, n_w;
  if (f(&n_arg, &n_res, &n_iw, &n_w) == 0 && n_arg <= max_arg && n_res <= max_res &&
      n_iw <= max_iw && n_w <= max_w)
    return 0;
  fprintf(stderr, "%s: %s needs arg %lld, res %lld, iw %lld, w %lld; the static arrays have "
          "%ld, %ld, %ld, %ld\n", program, name, (long long)n_arg, (long long)n_res,
          (long long)n_iw, (long long)n_w, max_arg, max_res, max_iw, max_w);
  return 1;
}

#endif
