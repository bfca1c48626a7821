/* The moving command r in C: the command table of nsctrl/trajectory/table.py (a
 * trajectory's piecewise polynomials, segment by segment) evaluated into r at any time.
 * The sampled loop (loop.c) evaluates it every period; from Python, `command` gives rows of
 * r at given times (the tests) and a CommandTable (`command_table`: the table copied and
 * checked once) one row per call (Controller.step). Part of the extension of module.c.
 *
 * The operations are those of nsctrl/trajectory/spline.py (Hermite5) and waypoints.py
 * (WaypointRotation), in the same order, so the rows are NumPy's to the last bit where the
 * C library's pow(u, 3) is NumPy's (tests/test_trajectory_table.py measures it). */
#include "nsctrl_call.h"
#include <math.h>
#include <string.h>

#pragma STDC FP_CONTRACT OFF /* no fused multiply-add: NumPy's rounding, operation by operation */

enum { POLY = 0, GEODESIC = 1, HEADER = 7 };

/* The segment i in [0, N-1] of time t: the last knot t_i <= t, clipped (NumPy's
 * searchsorted(t, t, "right") - 1, clipped). The segment of the last call or the next one
 * (the loop's step), else by bisection. */
static int segment(nsctrl_piece *P, double t) {
  int i = P->seg, N = P->N;
  if (i < N - 1 && P->t[i + 1] <= t) ++i;
  if (!((i == 0 || P->t[i] <= t) && (i == N - 1 || t < P->t[i + 1]))) {
    int lo = 0, hi = N - 1;
    while (lo < hi) {
      int mid = (lo + hi + 1) / 2;
      if (P->t[mid] <= t) lo = mid;
      else hi = mid - 1;
    }
    i = lo;
  }
  return P->seg = i;
}

static double clip01(double u) { return u < 0.0 ? 0.0 : u > 1.0 ? 1.0 : u; }

/* A piecewise quintic in u = (t - t_i) / h_i (Hermite5): position, its rate and its
 * acceleration in time; before t_0 and after t_N the end value at rest. */
static void eval_poly(nsctrl_piece *P, double t, double *r) {
  int i = segment(P, t), d = P->d;
  double h = P->t[i + 1] - P->t[i], u = clip01((t - P->t[i]) / h), h2 = h * h;
  int outside = t < P->t[0] || t > P->t[P->N];
  const double *c = P->coef + (size_t)i * 6 * d;
  for (int j = 0; j < d; ++j) {
    double c0 = c[j], c1 = c[d + j], c2 = c[2 * d + j], c3 = c[3 * d + j], c4 = c[4 * d + j],
           c5 = c[5 * d + j];
    r[P->off[0] + j] = c0 + u * (c1 + u * (c2 + u * (c3 + u * (c4 + u * c5))));
    r[P->off[1] + j] =
        outside ? 0.0 : (c1 + u * (2 * c2 + u * (3 * c3 + u * (4 * c4 + u * 5 * c5)))) / h;
    r[P->off[2] + j] = outside ? 0.0 : (2 * c2 + u * (6 * c3 + u * (12 * c4 + u * 20 * c5))) / h2;
  }
}

/* Orientation waypoints (WaypointRotation): phi = s(u) d_i about the anchor R_i,
 * s(u) = 10u^3 - 15u^4 + 6u^5; from t_N on phi = 0 about R_N (the last waypoint). */
static void eval_geodesic(nsctrl_piece *P, double t, double *r) {
  int N = P->N, i = segment(P, t), after = t >= P->t[N];
  double h = P->t[i + 1] - P->t[i], u = clip01((t - P->t[i]) / h), h2 = h * h;
  double s = pow(u, 3) * (10 - 15 * u + 6 * (u * u)), ds = 30 * (u * u) * ((1 - u) * (1 - u)),
         dds = 60 * u * (1 - u) * (1 - 2 * u);
  if (after) s = 0.0;
  const double *dv = P->coef + 3 * i;
  for (int j = 0; j < 3; ++j) {
    r[P->off[0] + j] = s * dv[j];
    r[P->off[1] + j] = ds / h * dv[j];
    r[P->off[2] + j] = dds / h2 * dv[j];
  }
  memcpy(r + P->off[3], P->Ra + 9 * (after ? N : i), 9 * sizeof(double));
}

void nsctrl_command_eval(nsctrl_command *cmd, double t, double *r) {
  for (int b = 0; b < cmd->n; ++b) {
    nsctrl_piece *P = &cmd->piece[b];
    if (P->kind == POLY) eval_poly(P, t, r);
    else eval_geodesic(P, t, r);
  }
}

static int bad_table(const char *fname, const char *why, long long b) {
  PyErr_Format(PyExc_ValueError, "%s: command table: %s (piece %lld)", fname, why, b);
  return -1;
}

/* Read one piece at tab[*k]: header, knots (strictly increasing), coefficients, anchors. */
static int open_piece(nsctrl_piece *P, const double *tab, npy_intp size, npy_intp *k,
                      casadi_int nr, const char *fname, long long b) {
  if (*k + HEADER > size) return bad_table(fname, "truncated header", b);
  const double *h = tab + *k;
  P->kind = (int)h[0], P->N = (int)h[1], P->d = (int)h[2], P->seg = 0;
  for (int j = 0; j < 4; ++j) P->off[j] = (int)h[3 + j];
  if ((P->kind != POLY && P->kind != GEODESIC) || P->N < 1 || P->d < 1 ||
      (P->kind == GEODESIC && P->d != 3))
    return bad_table(fname, "unknown kind, no segment or no coordinate", b);
  for (int j = 0; j < 3; ++j)
    if (P->off[j] < 0 || P->off[j] + P->d > nr) return bad_table(fname, "offset outside r", b);
  if (P->kind == GEODESIC ? P->off[3] < 0 || P->off[3] + 9 > nr : P->off[3] != -1)
    return bad_table(fname, "anchor offset outside r", b);
  npy_intp n_coef = P->kind == POLY ? (npy_intp)6 * P->N * P->d : (npy_intp)3 * P->N;
  npy_intp n_ra = P->kind == GEODESIC ? (npy_intp)9 * (P->N + 1) : 0;
  *k += HEADER;
  if (*k + P->N + 1 + n_coef + n_ra > size) return bad_table(fname, "truncated data", b);
  P->t = tab + *k, P->coef = P->t + P->N + 1, P->Ra = n_ra ? P->coef + n_coef : NULL;
  for (int i = 0; i < P->N; ++i)
    if (!(P->t[i + 1] > P->t[i])) return bad_table(fname, "knots not strictly increasing", b);
  *k += P->N + 1 + n_coef + n_ra;
  return 0;
}

/* Read the pieces of the table tab[0..size) for a command of nr entries (the pointers of cmd
 * point into tab, which stays the caller's); -1 and a ValueError naming fname if malformed. */
static int command_read(nsctrl_command *cmd, const double *tab, npy_intp size, casadi_int nr,
                        const char *fname) {
  memset(cmd, 0, sizeof *cmd);
  npy_intp k = 1;
  if (!(tab[0] >= 0 && tab[0] <= NSCTRL_MAX_PIECES) || tab[0] != (int)tab[0])
    return bad_table(fname, "the piece count is not 0 .. NSCTRL_MAX_PIECES", 0);
  cmd->n = (int)tab[0];
  for (int b = 0; b < cmd->n; ++b)
    if (open_piece(&cmd->piece[b], tab, size, &k, nr, fname, b)) return -1;
  if (k != size) return bad_table(fname, "entries left over after the last piece", cmd->n);
  return 0;
}

/* The table as a 1-D C-contiguous float64 array of at least one entry: its data and size. */
static int table_data(PyObject *table, const char *fname, const double **tab, npy_intp *size) {
  PyArrayObject *a = (PyArrayObject *)table;
  if (!PyArray_Check(table) || PyArray_NDIM(a) != 1 || PyArray_TYPE(a) != NPY_DOUBLE ||
      !PyArray_IS_C_CONTIGUOUS(a) || PyArray_SIZE(a) < 1) {
    PyErr_Format(PyExc_TypeError, "%s: command must be a 1-D C-contiguous float64 array (the "
                 "command table of nsctrl/trajectory/table.py)", fname);
    return -1;
  }
  *tab = (const double *)PyArray_DATA(a), *size = PyArray_SIZE(a);
  return 0;
}

int nsctrl_command_open(nsctrl_command *cmd, PyObject *table, casadi_int nr, const char *fname) {
  const double *tab;
  npy_intp size;
  memset(cmd, 0, sizeof *cmd);
  return table_data(table, fname, &tab, &size) ? -1 : command_read(cmd, tab, size, nr, fname);
}

/* command(*, command, t, r) -> None                                     (keywords only)
 *
 * Rows of the command r at the times t (s, K of them): r (K rows of the command's length,
 * holding its constant parts, e.g. its value at t = 0) is written in place, row j with the
 * pieces of the table `command` at t[j], as the loop does every period. */
PyObject *nsctrl_command_rows(PyObject *mod, PyObject *args, PyObject *kw) {
  static char *kwlist[] = {"command", "t", "r", NULL};
  const char *f = "command";
  PyObject *otab, *ot, *orr;
  if (keywords_only(args, kw, kwlist, f) ||
      !PyArg_ParseTupleAndKeywords(args, kw, "OOO:command", kwlist, &otab, &ot, &orr))
    return NULL;
  double *t, *r;
  npy_intp K = PyArray_Check(ot) ? PyArray_SIZE((PyArrayObject *)ot) : 0;
  npy_intp nr = K && PyArray_Check(orr) ? PyArray_SIZE((PyArrayObject *)orr) / K : 0;
  nsctrl_command cmd;
  if (check_vec(ot, K, f, "t", 0, &t) || check_vec(orr, K * nr, f, "r", 1, &r) ||
      nsctrl_command_open(&cmd, otab, (casadi_int)nr, f))
    return NULL;
  for (npy_intp j = 0; j < K; ++j) nsctrl_command_eval(&cmd, t[j], r + j * nr);
  Py_RETURN_NONE;
}

/* ---- CommandTable: a table read and checked once, evaluated at every step ----------- *
 * command_table(*, command, size) -> CommandTable                       (keywords only)
 *
 * The table `command` for a command r of `size` entries, copied (later changes to the
 * caller's array do not reach it) and checked once (ValueError naming what is wrong, as
 * `command`); then table(t, r) writes the moving parts of r (`size` float64, in place) at
 * the time t (s) by nsctrl_command_eval: constant time per call whatever the number of
 * segments (the segment search starts from the last call's), as in the loop. Controller
 * keeps one (nsctrl/controller.py). `table` is a read-only view of the copy. */
typedef struct {
  PyObject_HEAD
  nsctrl_command cmd;
  double *tab; /* the owned copy the pieces point into */
  npy_intp size;
  casadi_int nr;
} TableObject;

static void Table_dealloc(TableObject *self) {
  PyMem_Free(self->tab);
  Py_TYPE(self)->tp_free((PyObject *)self);
}

static PyObject *Table_call(TableObject *self, PyObject *args, PyObject *kw) {
  double t, *r;
  PyObject *orr;
  if (kw && PyDict_Size(kw)) return PyErr_Format(PyExc_TypeError, "CommandTable(t, r): positional only");
  if (!PyArg_ParseTuple(args, "dO:CommandTable", &t, &orr) ||
      check_vec(orr, self->nr, "CommandTable", "r", 1, &r))
    return NULL;
  nsctrl_command_eval(&self->cmd, t, r);
  Py_RETURN_NONE;
}

static PyObject *Table_get_table(TableObject *self, void *closure) {
  npy_intp dims[1] = {self->size};
  PyObject *a = PyArray_SimpleNewFromData(1, dims, NPY_DOUBLE, self->tab);
  if (!a) return NULL;
  PyArray_CLEARFLAGS((PyArrayObject *)a, NPY_ARRAY_WRITEABLE);
  Py_INCREF(self);
  if (PyArray_SetBaseObject((PyArrayObject *)a, (PyObject *)self) < 0) {
    Py_DECREF(a);
    return NULL;
  }
  return a;
}

static PyObject *Table_get_size(TableObject *self, void *closure) {
  return PyLong_FromLongLong((long long)self->nr);
}

static PyGetSetDef Table_getset[] = {
    {"table", (getter)Table_get_table, NULL, "the table read (a read-only copy)", NULL},
    {"size", (getter)Table_get_size, NULL, "the entries of r", NULL},
    {NULL, NULL, NULL, NULL, NULL}};

static PyTypeObject TableType = {
    PyVarObject_HEAD_INIT(NULL, 0).tp_name = "nsctrl.CommandTable",
    .tp_basicsize = sizeof(TableObject),
    .tp_dealloc = (destructor)Table_dealloc,
    .tp_call = (ternaryfunc)Table_call,
    .tp_flags = Py_TPFLAGS_DEFAULT,
    .tp_getset = Table_getset,
    .tp_doc = "table(t, r): the moving parts of r at t from a command table read once "
              "(csrc/command.c)",
};

int nsctrl_command_ready(void) { return PyType_Ready(&TableType); }

PyObject *nsctrl_command_table(PyObject *mod, PyObject *args, PyObject *kw) {
  static char *kwlist[] = {"command", "size", NULL};
  const char *f = "command_table";
  PyObject *otab;
  long long nr;
  const double *tab;
  npy_intp size;
  if (keywords_only(args, kw, kwlist, f) ||
      !PyArg_ParseTupleAndKeywords(args, kw, "OL:command_table", kwlist, &otab, &nr) ||
      table_data(otab, f, &tab, &size))
    return NULL;
  if (nr < 0) return PyErr_Format(PyExc_ValueError, "%s: size = %lld is negative", f, nr);
  TableObject *h = PyObject_New(TableObject, &TableType);
  if (!h) return NULL;
  h->tab = PyMem_Malloc((size_t)size * sizeof(double));
  h->size = size, h->nr = (casadi_int)nr;
  if (!h->tab) {
    Py_DECREF(h);
    return PyErr_NoMemory();
  }
  memcpy(h->tab, tab, (size_t)size * sizeof(double));
  if (command_read(&h->cmd, h->tab, size, h->nr, f)) {
    Py_DECREF(h);
    return NULL;
  }
  return (PyObject *)h;
}
