/* One cycle of the Franka torque loop in C (nsctrl/franka/loop.py; docs/franka.md): the
 * generated controller step, the torque-rate and effort limits with the joint observer's
 * correction, the guards and the recording of the cycle, in one call that allocates
 * nothing. Part of the extension of module.c; Python keeps the loop itself (the robot's
 * readOnce / writeOnce, the clock, the stop request) and the guards' messages. */
#include "nsctrl_call.h"
#include <math.h>

typedef struct {
  PyObject_HEAD
  call_t law;
  casadi_int n, ns, ny, nr, nc;
  long long rows, table_rows;
  double Ts, rate_step, gain, t;
  int clip_effort, xi;
  double *p, *C, *Rt, *s, *sent, *tau_max, *lo, *hi, *vmax;
  double *rt, *rq, *rdq, *rtau_law, *rtau, *ry, *rs, *rbite;
  int ai_t, ai_q, ai_dq, ai_s, ai_r, ai_p, ai_c, o_tau, o_s, o_y;
  casadi_int np;
  double prev[64], s_next[256];
  PyObject *keep; /* the dict of fields: owns every array bound above */
} CycleObject;

static void Cycle_dealloc(CycleObject *self) {
  call_close(&self->law);
  Py_XDECREF(self->keep);
  Py_TYPE(self)->tp_free((PyObject *)self);
}

/* The torque limits of docs/franka.md ("On the robot"): the sent torque moves by at most
 * rate_step (N m) from the previous one and, unless the law clips already, stays within
 * +-tau_max; the observer state (block xi of s_next) gets gain (tau_sent - tau), gain =
 * Ts g_dis, as if the law had computed the sent torque. Returns the largest cut (N m);
 * a non-finite law torque holds the previous command and returns NAN. */
static double limit(CycleObject *c, const double *tau) {
  double bite = 0.0;
  for (casadi_int i = 0; i < c->n; ++i)
    if (!isfinite(tau[i])) {
      memcpy(c->sent, c->prev, c->n * sizeof(double));
      return NAN;
    }
  for (casadi_int i = 0; i < c->n; ++i) {
    double u = fmin(fmax(tau[i], c->prev[i] - c->rate_step), c->prev[i] + c->rate_step);
    if (c->clip_effort) u = fmin(fmax(u, -c->tau_max[i]), c->tau_max[i]);
    double d = u - tau[i];
    if (fabs(d) > bite) bite = fabs(d);
    c->s_next[c->xi + i] += c->gain * d;
    c->sent[i] = c->prev[i] = u;
  }
  return bite;
}

/* The guards: 1 + j when joint j is outside [lo, hi] (the limits less the margin; NaN
 * included), else -(1 + j) for the joint with the largest |dq| / vmax when one exceeds
 * vmax, else 0. */
static int guard(const CycleObject *c, const double *q, const double *dq) {
  int fast = -1;
  double worst = 1.0;
  for (casadi_int j = 0; j < c->n; ++j)
    if (!(q[j] >= c->lo[j] && q[j] <= c->hi[j])) return (int)j + 1;
  for (casadi_int j = 0; j < c->n; ++j) {
    double ratio = fabs(dq[j]) / c->vmax[j];
    if (!(ratio <= worst)) {
      worst = isnan(ratio) ? INFINITY : ratio;
      fast = (int)j;
    }
  }
  return fast < 0 ? 0 : -(fast + 1);
}

/* cycle(r, k, q, dq) -> code: the law at t = k Ts with rows k of C and Rt, the limits,
 * row r of the records (t, q, dq, tau_law, tau = sent, y, s, bite), s updated in place,
 * the torque to send in `sent`; code 0, or a guard (see guard()), or n + 1 when the law's
 * torque is not finite (the previous command held). */
static PyObject *Cycle_call(CycleObject *c, PyObject *args, PyObject *kw) {
  long long r, k;
  PyObject *oq, *odq;
  double *q, *dq;
  if (kw && PyDict_Size(kw)) return PyErr_Format(PyExc_TypeError, "cycle(): positional only");
  if (!PyArg_ParseTuple(args, "LLOO:cycle", &r, &k, &oq, &odq) ||
      check_vec(oq, c->n, "cycle", "q", 0, &q) || check_vec(odq, c->n, "cycle", "dq", 0, &dq))
    return NULL;
  if (r < 0 || r >= c->rows || k < 0 || k >= c->table_rows)
    return PyErr_Format(PyExc_IndexError, "cycle(): row r = %lld of %lld or k = %lld of %lld",
                        r, c->rows, k, c->table_rows);
  casadi_int n = c->n;
  double *tau = c->rtau_law + r * n;
  c->t = (double)k * c->Ts;
  c->law.arg[c->ai_q] = q, c->law.arg[c->ai_dq] = dq;
  c->law.arg[c->ai_r] = c->Rt + k * c->nr, c->law.arg[c->ai_c] = c->C + k * c->nc;
  c->law.res[c->o_tau] = tau, c->law.res[c->o_y] = c->ry + r * c->ny;
  call_eval(&c->law);
  double bite = limit(c, tau);
  memcpy(c->s, c->s_next, c->ns * sizeof(double));
  c->rt[r] = c->t, c->rbite[r] = bite;
  memcpy(c->rq + r * n, q, n * sizeof(double));
  memcpy(c->rdq + r * n, dq, n * sizeof(double));
  memcpy(c->rtau + r * n, c->sent, n * sizeof(double));
  memcpy(c->rs + r * c->ns, c->s, c->ns * sizeof(double));
  int code = guard(c, q, dq);
  if (!code && isnan(bite)) code = (int)n + 1;
  return PyLong_FromLong(code);
}

static PyTypeObject CycleType = {
    PyVarObject_HEAD_INIT(NULL, 0).tp_name = "nsctrl.Cycle",
    .tp_basicsize = sizeof(CycleObject),
    .tp_dealloc = (destructor)Cycle_dealloc,
    .tp_call = (ternaryfunc)Cycle_call,
    .tp_flags = Py_TPFLAGS_DEFAULT,
    .tp_doc = "cycle(r, k, q, dq) -> code: one Franka torque-loop cycle (csrc/cycle.c)",
};

int nsctrl_cycle_ready(void) { return PyType_Ready(&CycleType); }

/* Positions of the law's inputs and outputs by name, the sizes from the generated code. */
static int cycle_bind(CycleObject *c) {
  const nsctrl_entry *e = c->law.e;
  c->ai_t = io_index(e, "t", 0), c->ai_q = io_index(e, "q", 0), c->ai_dq = io_index(e, "dq", 0);
  c->ai_s = io_index(e, "s", 0), c->ai_r = io_index(e, "r", 0), c->ai_p = io_index(e, "p", 0);
  c->ai_c = io_index(e, "c", 0), c->o_tau = io_index(e, "tau", 1);
  c->o_s = io_index(e, "s_next", 1), c->o_y = io_index(e, "y", 1);
  if (PyErr_Occurred()) return -1;
  c->n = io_rows(e, c->ai_q, 0), c->ns = io_rows(e, c->ai_s, 0), c->ny = io_rows(e, c->o_y, 1);
  c->nr = io_rows(e, c->ai_r, 0), c->nc = io_rows(e, c->ai_c, 0), c->np = io_rows(e, c->ai_p, 0);
  if (c->n > 64 || c->ns > 256) {
    PyErr_SetString(PyExc_RuntimeError, "cycle: dimensions too large");
    return -1;
  }
  return 0;
}

/* cycle(*, law, p, C, Rt, s, Ts, rate_step, tau_max, clip_effort, gain, xi, q_lower, q_upper,
 *       dq_max, sent, rec_t, rec_q, rec_dq, rec_tau_law, rec_tau, rec_y, rec_s, rec_bite)
 *   -> Cycle                                                             (keywords only)
 *
 * law: the generated controller step (<kind>_<task>_step); C (table_rows, nc) and Rt
 * (table_rows, nr): the parameter and command tables; s: the controller state (updated
 * in place each cycle); rate_step = torque rate x Ts (N m); tau_max (N m) applied when
 * clip_effort; gain = Ts g_dis and xi the offset of the observer block in s; q_lower,
 * q_upper (rad, the limits less the guard margin) and dq_max (rad/s): the guards; sent:
 * where each cycle leaves the torque to send; rec_*: the recorder's arrays (rows of t,
 * q, dq, tau_law, tau, y, s, bite), written at row r of each call. */
PyObject *nsctrl_cycle(PyObject *mod, PyObject *args, PyObject *kw) {
  static char *kwlist[] = {"law", "p", "C", "Rt", "s", "Ts", "rate_step", "tau_max",
                           "clip_effort", "gain", "xi", "q_lower", "q_upper", "dq_max", "sent",
                           "rec_t", "rec_q", "rec_dq", "rec_tau_law", "rec_tau", "rec_y",
                           "rec_s", "rec_bite", NULL};
  const char *name, *f = "cycle";
  PyObject *o[20];
  double Ts, rate_step, gain;
  int clip, xi;
  if (keywords_only(args, kw, kwlist, f) ||
      !PyArg_ParseTupleAndKeywords(args, kw, "sOOOOddOpdiOOOOOOOOOOOO:cycle", kwlist, &name,
                                   &o[0], &o[1], &o[2], &o[3], &Ts, &rate_step, &o[4], &clip,
                                   &gain, &xi, &o[5], &o[6], &o[7], &o[8], &o[9], &o[10],
                                   &o[11], &o[12], &o[13], &o[14], &o[15], &o[16]))
    return NULL;
  CycleObject *c = PyObject_New(CycleObject, &CycleType);
  if (!c) return NULL;
  memset((char *)c + sizeof(PyObject), 0, sizeof(CycleObject) - sizeof(PyObject));
  c->Ts = Ts, c->rate_step = rate_step, c->gain = gain, c->clip_effort = clip, c->xi = xi;
  Py_INCREF(kw);
  c->keep = kw;
  if (call_open(&c->law, name) || cycle_bind(c)) goto fail;
  casadi_int n = c->n, ns = c->ns;
  npy_intp R = PyArray_Check(o[9]) ? PyArray_SIZE((PyArrayObject *)o[9]) : -1;
  npy_intp T = PyArray_Check(o[1]) && c->nc ? PyArray_SIZE((PyArrayObject *)o[1]) / c->nc : -1;
  c->rows = R, c->table_rows = T;
  if (xi < 0 || xi + n > ns) {
    PyErr_Format(PyExc_ValueError, "cycle: observer block %d..%lld outside s (%lld)", xi,
                 (long long)(xi + n), (long long)ns);
    goto fail;
  }
  if (check_vec(o[0], c->np, f, "p", 0, &c->p) || check_vec(o[1], T * c->nc, f, "C", 0, &c->C) ||
      check_vec(o[2], T * c->nr, f, "Rt", 0, &c->Rt) || check_vec(o[3], ns, f, "s", 1, &c->s) ||
      check_vec(o[4], n, f, "tau_max", 0, &c->tau_max) ||
      check_vec(o[5], n, f, "q_lower", 0, &c->lo) || check_vec(o[6], n, f, "q_upper", 0, &c->hi) ||
      check_vec(o[7], n, f, "dq_max", 0, &c->vmax) || check_vec(o[8], n, f, "sent", 1, &c->sent) ||
      check_vec(o[9], R, f, "rec_t", 1, &c->rt) || check_vec(o[10], R * n, f, "rec_q", 1, &c->rq) ||
      check_vec(o[11], R * n, f, "rec_dq", 1, &c->rdq) ||
      check_vec(o[12], R * n, f, "rec_tau_law", 1, &c->rtau_law) ||
      check_vec(o[13], R * n, f, "rec_tau", 1, &c->rtau) ||
      check_vec(o[14], R * c->ny, f, "rec_y", 1, &c->ry) ||
      check_vec(o[15], R * ns, f, "rec_s", 1, &c->rs) || check_vec(o[16], R, f, "rec_bite", 1, &c->rbite))
    goto fail;
  c->law.arg[c->ai_t] = &c->t, c->law.arg[c->ai_s] = c->s, c->law.arg[c->ai_p] = c->p;
  c->law.res[c->o_s] = c->s_next;
  return (PyObject *)c;
fail:
  Py_DECREF(c);
  return NULL;
}
