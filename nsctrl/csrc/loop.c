/* nsctrl's closed loops in C: the sampled loop `simulate` (generated controller + RK4
 * plant + disturbances + sensing, the moving command from command.c) and the continuous
 * loop `integrate`, both called from nsctrl/library.py with their fields by keyword. Part
 * of the extension of module.c. */
#include "nsctrl_call.h"
#include <math.h>
#include <stdint.h>
#include <string.h>

/* Seeded white noise, counter-based (no state to carry between calls): the standard
 * normal of period k and channel j, by Box-Muller from two splitmix64 draws. */
static uint64_t splitmix64(uint64_t x) {
  x += 0x9E3779B97F4A7C15ULL;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ULL;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBULL;
  return x ^ (x >> 31);
}

static double gauss(uint64_t seed, long long k, long long j) {
  uint64_t a = splitmix64(seed ^ splitmix64((uint64_t)k * 1024u + (uint64_t)j));
  uint64_t b = splitmix64(a);
  double u1 = ((double)(a >> 11) + 1.0) * 0x1.0p-53, u2 = (double)(b >> 11) * 0x1.0p-53;
  return sqrt(-2.0 * log(u1)) * cos(6.283185307179586 * u2);
}

/* One call of the sampled loop: settings, the arrays it reads and writes, the scratch
 * vectors of a period, and the three generated functions. */
typedef struct {
  long long k0, k1, n_periods, substeps, record_every, cond_index, row0;
  unsigned long long seed;
  int limit_stop, noisy, ci_r, disturbed;
  double Ts, dq_limit, cond_stop, t, h;
  casadi_int n, ns, ny, np, nc, nd, nr, r_stride;
  double *q, *dq, *s, *pp, *pc, *c, *r, *quant, *lo, *hi, *dd, *qs, *dqs;
  double *rt, *rq, *rdq, *rtau, *rs, *ry, *rqm, *rdqm;
  double qm[64], dqm[64], tau[64], tau_ext[64], tau_p[64], s_next[256], y[256], q_next[64],
      dq_next[64], r_now[256];
  nsctrl_command cmd;
  call_t ctrl, rk4, dist;
} loop_t;

/* The loop's arrays, each checked against the size the generated functions give. */
typedef struct {
  PyObject *q, *dq, *s, *pp, *pc, *c, *r, *cmd, *quant, *lo, *hi, *d, *qs, *dqs, *rt, *rq, *rdq,
      *rtau, *rs, *ry, *rqm, *rdqm;
} loop_arrays;

static int loop_check(loop_t *L, const loop_arrays *A) {
  const char *f = "simulate";
  casadi_int n = L->n;
  if (L->cond_index < 0 || L->cond_index >= L->ny) {
    PyErr_Format(PyExc_ValueError, "simulate: cond_index %lld outside y (%lld entries)",
                 L->cond_index, (long long)L->ny);
    return -1;
  }
  /* the rec_* arrays hold rows rec_row0 .. rec_row0 + R - 1 (R = the entries of rec_t): every
   * row this call records, ceil(k0 / record_every) .. ceil(k_last / record_every), must be there */
  if (!PyArray_Check(A->rt) || L->record_every < 1 || L->k0 < 0) {
    PyErr_SetString(PyExc_TypeError, "simulate: rec_t must be an array, record_every >= 1, k0 >= 0");
    return -1;
  }
  long long R = (long long)PyArray_SIZE((PyArrayObject *)A->rt), re = L->record_every;
  long long k_last = L->k1 > L->n_periods ? L->n_periods : L->k1 - 1;
  long long r_first = (L->k0 + re - 1) / re, r_last = (k_last + re - 1) / re;
  if (k_last >= L->k0 && (L->row0 < 0 || L->row0 > r_first || r_last >= L->row0 + R)) {
    PyErr_Format(PyExc_ValueError,
                 "simulate: the rec_* arrays hold rows %lld .. %lld, this call records %lld .. %lld",
                 L->row0, L->row0 + R - 1, r_first, r_last);
    return -1;
  }
  if (check_vec(A->q, n, f, "q", 1, &L->q) || check_vec(A->dq, n, f, "dq", 1, &L->dq) ||
      check_vec(A->s, L->ns, f, "s", 1, &L->s) || check_vec(A->pp, L->np, f, "p_plant", 0, &L->pp) ||
      check_vec(A->pc, L->np, f, "p_ctrl", 0, &L->pc) || check_vec(A->c, L->nc, f, "c", 0, &L->c) ||
      check_vec(A->quant, n, f, "quantum", 0, &L->quant) ||
      check_vec(A->lo, n, f, "q_lower", 0, &L->lo) || check_vec(A->hi, n, f, "q_upper", 0, &L->hi) ||
      check_vec(A->d, L->nd, f, "d", 0, &L->dd) || check_vec(A->qs, n, f, "q_std", 0, &L->qs) ||
      check_vec(A->dqs, n, f, "dq_std", 0, &L->dqs) || check_vec(A->rt, R, f, "rec_t", 1, &L->rt) ||
      check_vec(A->rq, R * n, f, "rec_q", 1, &L->rq) ||
      check_vec(A->rdq, R * n, f, "rec_dq", 1, &L->rdq) ||
      check_vec(A->rtau, R * n, f, "rec_tau", 1, &L->rtau) ||
      check_vec(A->rs, R * L->ns, f, "rec_s", 1, &L->rs) ||
      check_vec(A->ry, R * L->ny, f, "rec_y", 1, &L->ry))
    return -1;
  /* r: the command at t = 0, one row, its moving parts rewritten every period from the table
   * `command` (command.c); with an empty table, one row (a constant command) or one row per
   * instant k0 .. the last of this call (a command the caller evaluated) */
  if (nsctrl_command_open(&L->cmd, A->cmd, L->nr, f)) return -1;
  long long rows = (L->k1 > L->n_periods ? L->n_periods : L->k1 - 1) - L->k0 + 1;
  int one_row = L->cmd.n || (PyArray_Check(A->r) && PyArray_SIZE((PyArrayObject *)A->r) == L->nr);
  L->r_stride = one_row ? 0 : L->nr;
  if (check_vec(A->r, one_row ? L->nr : rows * L->nr, f, "r", 0, &L->r)) return -1;
  memcpy(L->r_now, L->r, L->nr * sizeof(double));
  L->noisy = 0;
  for (casadi_int i = 0; i < n; ++i) L->noisy |= L->qs[i] > 0 || L->dqs[i] > 0;
  /* d all zero (no [disturbance]: amplitudes, windows and frequencies 0): tau_ext is +0.0 at
   * every instant (J^T 0 times a window of 0, plus 0; +0.0 whatever the signs of J's entries),
   * so the disturbance function (the tip Jacobian, n sin/cos) is not called every period */
  L->disturbed = 0;
  for (casadi_int i = 0; i < L->nd; ++i) L->disturbed |= L->dd[i] != 0;
  memset(L->tau_ext, 0, sizeof L->tau_ext);
  L->rqm = L->rdqm = NULL;
  if (L->noisy ? check_vec(A->rqm, R * n, f, "rec_q_meas", 1, &L->rqm) ||
                     check_vec(A->rdqm, R * n, f, "rec_dq_meas", 1, &L->rdqm)
               : check_vec(A->rqm, 0, f, "rec_q_meas", 1, &L->rqm) ||
                     check_vec(A->rdqm, 0, f, "rec_dq_meas", 1, &L->rdqm))
    return -1;
  if (!L->noisy) L->rqm = L->rdqm = NULL;
  return 0;
}

/* The input and output positions of the three functions, found by name, bound to the
 * loop's vectors (the sizes come from the generated code itself). */
static int loop_bind(loop_t *L, const loop_arrays *A) {
  const nsctrl_entry *c = L->ctrl.e, *p = L->rk4.e, *d = L->dist.e;
  int ci_t = io_index(c, "t", 0), ci_q = io_index(c, "q", 0), ci_dq = io_index(c, "dq", 0),
      ci_s = io_index(c, "s", 0), ci_r = io_index(c, "r", 0), ci_p = io_index(c, "p", 0),
      ci_c = io_index(c, "c", 0),
      co_tau = io_index(c, "tau", 1), co_s = io_index(c, "s_next", 1), co_y = io_index(c, "y", 1),
      pi_q = io_index(p, "q", 0), pi_dq = io_index(p, "dq", 0), pi_tau = io_index(p, "tau", 0),
      pi_dt = io_index(p, "dt", 0), pi_p = io_index(p, "p", 0), po_q = io_index(p, "q_next", 1),
      po_dq = io_index(p, "dq_next", 1), di_t = io_index(d, "t", 0), di_q = io_index(d, "q", 0),
      di_p = io_index(d, "p", 0), di_d = io_index(d, "d", 0), do_tau = io_index(d, "tau_ext", 1);
  if (PyErr_Occurred()) return -1;
  L->nd = io_rows(d, di_d, 0), L->n = io_rows(p, pi_q, 0), L->ns = io_rows(c, ci_s, 0);
  L->ny = io_rows(c, co_y, 1), L->np = io_rows(p, pi_p, 0), L->nc = io_rows(c, ci_c, 0);
  L->nr = io_rows(c, ci_r, 0);
  L->ci_r = ci_r;
  if (L->n > 64 || L->ns > 256 || L->ny > 256 || L->nr > 256) {
    PyErr_SetString(PyExc_RuntimeError, "simulate: dimensions too large");
    return -1;
  }
  if (loop_check(L, A)) return -1;
  call_t *C = &L->ctrl, *P = &L->rk4, *D = &L->dist;
  C->arg[ci_t] = &L->t, C->arg[ci_q] = L->qm, C->arg[ci_dq] = L->dqm, C->arg[ci_s] = L->s;
  C->arg[ci_p] = L->pc, C->arg[ci_c] = L->c, C->arg[ci_r] = L->r_now;
  C->res[co_tau] = L->tau, C->res[co_s] = L->s_next, C->res[co_y] = L->y;
  P->arg[pi_q] = L->q, P->arg[pi_dq] = L->dq, P->arg[pi_tau] = L->tau_p, P->arg[pi_dt] = &L->h;
  P->arg[pi_p] = L->pp, P->res[po_q] = L->q_next, P->res[po_dq] = L->dq_next;
  D->arg[di_t] = &L->t, D->arg[di_q] = L->q, D->arg[di_p] = L->pp, D->arg[di_d] = L->dd;
  D->res[do_tau] = L->tau_ext;
  return 0;
}

/* What the controller measures at instant k: q + q_std N(0,1), quantised, and dq + dq_std N(0,1). */
static void loop_measure(loop_t *L, long long k) {
  for (casadi_int i = 0; i < L->n; ++i) {
    double qn = L->q[i], dqn = L->dq[i];
    if (L->noisy) {
      qn += L->qs[i] * gauss(L->seed, k, 2 * i);
      dqn += L->dqs[i] * gauss(L->seed, k, 2 * i + 1);
    }
    L->qm[i] = L->quant[i] > 0 ? L->quant[i] * nearbyint(qn / L->quant[i]) : qn;
    L->dqm[i] = dqn;
  }
}

/* Record instant k at row ceil(k / record_every) (entry that - rec_row0 of the rec_* arrays). */
static void loop_record(loop_t *L, long long k) {
  casadi_int n = L->n, ns = L->ns, ny = L->ny;
  long long r = k / L->record_every + (k % L->record_every != 0) - L->row0;
  L->rt[r] = L->t;
  memcpy(L->rq + r * n, L->q, n * sizeof(double));
  memcpy(L->rdq + r * n, L->dq, n * sizeof(double));
  memcpy(L->rtau + r * n, L->tau, n * sizeof(double));
  memcpy(L->rs + r * ns, L->s, ns * sizeof(double));
  memcpy(L->ry + r * ny, L->y, ny * sizeof(double));
  if (L->noisy) {
    memcpy(L->rqm + r * n, L->qm, n * sizeof(double));
    memcpy(L->rdqm + r * n, L->dqm, n * sizeof(double));
  }
}

/* The plant over one period under tau + tau_ext (held), then the state checks: the status. */
static int loop_plant(loop_t *L) {
  casadi_int n = L->n;
  int status = 0;
  if (L->disturbed) call_eval(&L->dist);
  for (casadi_int i = 0; i < n; ++i) L->tau_p[i] = L->tau[i] + L->tau_ext[i];
  for (long long j = 0; j < L->substeps; ++j) {
    call_eval(&L->rk4);
    memcpy(L->q, L->q_next, n * sizeof(double));
    memcpy(L->dq, L->dq_next, n * sizeof(double));
  }
  memcpy(L->s, L->s_next, L->ns * sizeof(double));
  for (casadi_int i = 0; i < n; ++i) {
    if (!isfinite(L->q[i]) || !isfinite(L->dq[i])) status = 1;
    else if (fabs(L->dq[i]) > L->dq_limit) status = 2;
    else if (L->limit_stop && (L->q[i] < L->lo[i] || L->q[i] > L->hi[i]) && !status) status = 4;
  }
  return status;
}

/* Instants k0 .. k1-1 (and n_periods itself when k1 > n_periods); *k_out the instant reached. */
static int loop_run(loop_t *L, long long *k_out) {
  int status = 0;
  long long k, k_last = L->k1 > L->n_periods ? L->n_periods : L->k1 - 1;
  L->h = L->Ts / L->substeps;
  for (k = L->k0; k <= k_last; ++k) {
    L->t = (double)k * L->Ts;
    loop_measure(L, k);
    if (L->cmd.n) nsctrl_command_eval(&L->cmd, L->t, L->r_now);
    else L->ctrl.arg[L->ci_r] = L->r + (k - L->k0) * L->r_stride;
    call_eval(&L->ctrl);
    if (L->y[L->cond_index] > L->cond_stop) {
      status = 3;
      break;
    }
    if (k % L->record_every == 0 || k == L->n_periods) loop_record(L, k);
    if (k == L->n_periods) {
      k = L->n_periods + 1;
      break;
    }
    status = loop_plant(L);
    if (status) {
      ++k;
      break;
    }
  }
  *k_out = k;
  return status;
}

/* simulate(*, step, plant, disturbance, k0, k1, n_periods, substeps, Ts, record_every,
 *          dq_limit, cond_stop, cond_index, limit_stop, seed, q, dq, s, p_plant, p_ctrl, c, r,
 *          command, quantum, q_lower, q_upper, d, q_std, dq_std, rec_t, rec_q, rec_dq, rec_tau,
 *          rec_s, rec_y, rec_q_meas, rec_dq_meas[, rec_row0]) -> (status, k)  (keywords only)
 *
 * step, plant, disturbance: the generated controller step (<kind>_<task>_step), plant
 * (rk4) and disturbance functions. The plant is driven by tau + tau_ext, tau_ext =
 * disturbance(t_k, q_k, p_plant, d) held over the period. The controller sees q + q_std
 * N(0,1) (then quantised by `quantum`) and dq + dq_std N(0,1), seeded by `seed` per period
 * and joint; with noise (any std > 0) those measurements are recorded in rec_q_meas,
 * rec_dq_meas (otherwise these must be empty).
 *
 * Runs sampling instants k = k0 .. k1-1 (and k = n_periods itself when k1 > n_periods:
 * controller evaluated and recorded, no integration). q, dq, s are updated in place.
 * r is the command at t = 0 (one row) and `command` the table of its moving parts
 * (nsctrl/trajectory/table.py), evaluated into r at every instant (command.c); with a
 * table of no pieces, r is one row (a constant command) or one row per instant k0, k0 + 1,
 * ... of this call (a command the caller evaluated).
 * At instant k the controller maps (t, measured q, dq, s, r, p_ctrl, c) to (tau, s_next, y);
 * the plant maps (q, dq, tau, dt = Ts / substeps, p_plant) to (q_next, dq_next), substeps
 * times (arguments found by name). Samples with k % record_every == 0 or k == n_periods
 * are recorded at row r = ceil(k / record_every), entry r - rec_row0 of the rec_* arrays
 * (rec_row0 default 0: arrays of every row; a chunk of rows for a recording written to disk
 * as it comes, nsctrl/recording.py): they hold R = len(rec_t) rows, which must include every
 * row of this call's instants (else a ValueError).
 * status: 0 ok, 1 non-finite state, 2 |dq| above dq_limit, 3 cond(J J^T) (entry cond_index
 * of y) above cond_stop, 4 a joint outside [q_lower, q_upper] (only when limit_stop);
 * k: the instant reached. */
static int loop_parse(PyObject *args, PyObject *kw, loop_t *L, loop_arrays *A, const char **names) {
  static char *kwlist[] = {"step", "plant", "disturbance", "k0", "k1", "n_periods", "substeps",
                           "Ts", "record_every", "dq_limit", "cond_stop", "cond_index",
                           "limit_stop", "seed", "q", "dq", "s", "p_plant", "p_ctrl", "c", "r",
                           "command", "quantum", "q_lower", "q_upper", "d", "q_std", "dq_std",
                           "rec_t", "rec_q", "rec_dq", "rec_tau", "rec_s", "rec_y", "rec_q_meas",
                           "rec_dq_meas", "rec_row0", NULL};
  if (keywords_only(args, kw, kwlist, "simulate")) return -1;
  return PyArg_ParseTupleAndKeywords(
             args, kw, "sssLLLLdLddLpKOOOOOOOOOOOOOOOOOOOOOO|L:simulate", kwlist, &names[0],
             &names[1], &names[2], &L->k0, &L->k1, &L->n_periods, &L->substeps, &L->Ts,
             &L->record_every, &L->dq_limit, &L->cond_stop, &L->cond_index, &L->limit_stop,
             &L->seed, &A->q, &A->dq, &A->s, &A->pp, &A->pc, &A->c, &A->r, &A->cmd, &A->quant,
             &A->lo, &A->hi, &A->d, &A->qs, &A->dqs, &A->rt, &A->rq, &A->rdq, &A->rtau, &A->rs,
             &A->ry, &A->rqm, &A->rdqm, &L->row0)
             ? 0
             : -1;
}

PyObject *nsctrl_simulate(PyObject *mod, PyObject *args, PyObject *kw) {
  loop_t *L = PyMem_Calloc(1, sizeof(loop_t));
  if (!L) return PyErr_NoMemory();
  loop_arrays A;
  const char *names[3];
  PyObject *ret = NULL;
  long long k = 0;
  if (loop_parse(args, kw, L, &A, names) || call_open(&L->ctrl, names[0]) ||
      call_open(&L->rk4, names[1]) || call_open(&L->dist, names[2]) || loop_bind(L, &A))
    goto done;
  int status;
  Py_BEGIN_ALLOW_THREADS
  status = loop_run(L, &k);
  Py_END_ALLOW_THREADS
  ret = Py_BuildValue("iL", status, k);
done:
  call_close(&L->ctrl);
  call_close(&L->rk4);
  call_close(&L->dist);
  PyMem_Free(L);
  return ret;
}

/* integrate(*, rk4, out, n_steps, dt, x, p, c, rec_x, rec_y) -> (status, k)   (keywords only)
 *
 * A continuous closed loop with state x: at steps k = 0 .. n_steps records x and
 * y = out(x, p, c), and advances x by rk4(x, dt, p, c) for k < n_steps (rk4, out: the
 * generated <name>_rk4 and <name>_out). status: 0 ok, 1 non-finite state; k: the step
 * reached. Every step is recorded. */
PyObject *nsctrl_integrate(PyObject *mod, PyObject *args, PyObject *kw) {
  static char *kwlist[] = {"rk4", "out", "n_steps", "dt", "x", "p", "c", "rec_x", "rec_y", NULL};
  const char *rk_name, *out_name, *f = "integrate";
  long long n_steps;
  double dt;
  PyObject *ox, *op, *oc, *orx, *ory, *ret = NULL;
  double *x_next = NULL;
  if (keywords_only(args, kw, kwlist, f) ||
      !PyArg_ParseTupleAndKeywords(args, kw, "ssLdOOOOO:integrate", kwlist, &rk_name, &out_name,
                                   &n_steps, &dt, &ox, &op, &oc, &orx, &ory))
    return NULL;
  call_t rk, out;
  memset(&out, 0, sizeof out);
  if (call_open(&rk, rk_name) || call_open(&out, out_name)) goto done;
  int ri_x = io_index(rk.e, "x", 0), ri_dt = io_index(rk.e, "dt", 0), ri_p = io_index(rk.e, "p", 0),
      ri_c = io_index(rk.e, "c", 0), ro_x = io_index(rk.e, "x_next", 1),
      oi_x = io_index(out.e, "x", 0), oi_p = io_index(out.e, "p", 0),
      oi_c = io_index(out.e, "c", 0), oo_y = io_index(out.e, "y", 1);
  if (PyErr_Occurred()) goto done;
  casadi_int nx = io_rows(rk.e, ri_x, 0), np = io_rows(rk.e, ri_p, 0), nc = io_rows(rk.e, ri_c, 0);
  casadi_int ny = io_rows(out.e, oo_y, 1);
  double *x, *p, *c, *rx, *ry;
  if (check_vec(ox, nx, f, "x", 1, &x) || check_vec(op, np, f, "p", 0, &p) ||
      check_vec(oc, nc, f, "c", 0, &c) || check_vec(orx, (n_steps + 1) * nx, f, "rec_x", 1, &rx) ||
      check_vec(ory, (n_steps + 1) * ny, f, "rec_y", 1, &ry))
    goto done;
  if (!(x_next = PyMem_Calloc(nx, sizeof(double)))) {
    PyErr_NoMemory();
    goto done;
  }
  rk.arg[ri_x] = x, rk.arg[ri_dt] = &dt, rk.arg[ri_p] = p, rk.arg[ri_c] = c, rk.res[ro_x] = x_next;
  out.arg[oi_x] = x, out.arg[oi_p] = p, out.arg[oi_c] = c;
  int status = 0;
  long long k;
  Py_BEGIN_ALLOW_THREADS
  for (k = 0; k <= n_steps; ++k) {
    out.res[oo_y] = ry + k * ny;
    call_eval(&out);
    memcpy(rx + k * nx, x, nx * sizeof(double));
    if (k == n_steps) break;
    call_eval(&rk);
    memcpy(x, x_next, nx * sizeof(double));
    for (casadi_int i = 0; i < nx; ++i)
      if (!isfinite(x[i])) status = 1;
    if (status) {
      ++k;
      break;
    }
  }
  Py_END_ALLOW_THREADS
  ret = Py_BuildValue("iL", status, k);
done:
  PyMem_Free(x_next);
  call_close(&rk);
  call_close(&out);
  return ret;
}
