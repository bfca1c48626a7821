/* Timing helpers shared by the C programs that time the generated code:
 * benchmarks/harness.c, benchmarks/rk4_timing.c and examples/control_loop.c.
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

/* Seconds on the monotonic clock. */
static inline double nsctrl_now(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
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
