/* nsctrl's CPython extension: thin, allocation-free calls into the CasADi-generated
 * functions, and the closed-loop simulation loop (controller + RK4 plant) in C.
 *
 * Hand-written, generic over n: compiled once per generated library with
 *   -DNSCTRL_REGISTRY=nsctrl_n<n>_registry -DNSCTRL_MODINIT=PyInit__nsctrl_n<n>
 *   -DNSCTRL_MODNAME=\"_nsctrl_n<n>\"
 * together with generated/nsctrl_n<n>.c and generated/nsctrl_n<n>_registry.c.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#define NPY_NO_DEPRECATED_API NPY_1_7_API_VERSION
#include <numpy/arrayobject.h>
#include <math.h>
#include <stdint.h>
#include <string.h>
#include "nsctrl_registry.h"

extern const nsctrl_entry NSCTRL_REGISTRY[];

#define MAXIO 8

static const nsctrl_entry *find_entry(const char *name) {
  for (const nsctrl_entry *e = NSCTRL_REGISTRY; e->name; ++e)
    if (strcmp(e->name, name) == 0) return e;
  return NULL;
}

/* ---- Func: a generated function with its trailing inputs bound --------------------- */
typedef struct {
  PyObject_HEAD
  const nsctrl_entry *e;
  int n_in, n_out, n_free;
  casadi_int rows_in[MAXIO], cols_in[MAXIO], rows_out[MAXIO], cols_out[MAXIO];
  const casadi_real *arg[MAXIO * 4];
  casadi_real *res[MAXIO * 4];
  casadi_int *iw;
  casadi_real *w;
  PyObject *bound[MAXIO]; /* owned float64 arrays for the bound inputs */
} FuncObject;

static void Func_dealloc(FuncObject *self) {
  for (int i = 0; i < MAXIO; ++i) Py_XDECREF(self->bound[i]);
  PyMem_Free(self->iw);
  PyMem_Free(self->w);
  Py_TYPE(self)->tp_free((PyObject *)self);
}

static void shape_of(const casadi_int *sp, casadi_int *rows, casadi_int *cols) {
  *rows = sp[0];
  *cols = sp[1];
}

/* CasADi compact sparsity: {nrow, ncol, 1} means dense; else {nrow, ncol, colind..., row...} */
static int dense(const casadi_int *sp) { return sp[2] == 1 || sp[2 + sp[1]] == sp[0] * sp[1]; }

/* Convert obj to a contiguous float64 array of `size` finite entries; NULL + ValueError otherwise. */
static PyArrayObject *as_input(const FuncObject *f, int i, PyObject *obj) {
  const char *fname = f->e->name, *aname = f->e->name_in(i);
  casadi_int size = f->rows_in[i] * f->cols_in[i];
  PyArrayObject *a = (PyArrayObject *)PyArray_FROMANY(obj, NPY_DOUBLE, 0, 2, NPY_ARRAY_IN_ARRAY);
  if (!a) {
    PyErr_Clear();
    PyErr_Format(PyExc_ValueError, "%s(): %s must be an array of %lld floats, got %R", fname,
                 aname, (long long)size, obj);
    return NULL;
  }
  int ok = PyArray_SIZE(a) == size && (size == 1 ? PyArray_NDIM(a) <= 1 : PyArray_NDIM(a) == 1);
  if (!ok) {
    PyObject *shape = PyObject_GetAttrString((PyObject *)a, "shape");
    if (size == 1)
      PyErr_Format(PyExc_ValueError, "%s(): %s must be a scalar, got shape %R", fname, aname, shape);
    else
      PyErr_Format(PyExc_ValueError, "%s(): %s must have shape (%lld,), got shape %R", fname,
                   aname, (long long)size, shape);
    Py_XDECREF(shape);
    Py_DECREF(a);
    return NULL;
  }
  const double *d = (const double *)PyArray_DATA(a);
  for (casadi_int k = 0; k < size; ++k) {
    if (!isfinite(d[k])) {
      PyObject *v = PyFloat_FromDouble(d[k]);
      PyErr_Format(PyExc_ValueError, "%s(): %s[%lld] = %R is not finite", fname, aname,
                   (long long)k, v);
      Py_XDECREF(v);
      Py_DECREF(a);
      return NULL;
    }
  }
  return a;
}

/* The result of a call: the single output, or a tuple of them; takes the references in out. */
static PyObject *take_outputs(PyObject **out, int n_out) {
  PyObject *ret;
  if (n_out == 1) {
    ret = out[0];
    out[0] = NULL;
    return ret;
  }
  ret = PyTuple_New(n_out);
  if (!ret) return NULL;
  for (int j = 0; j < n_out; ++j) {
    PyTuple_SET_ITEM(ret, j, out[j]);
    out[j] = NULL;
  }
  return ret;
}

static PyObject *Func_call(FuncObject *self, PyObject *args, PyObject *kwargs) {
  Py_ssize_t nargs = PyTuple_GET_SIZE(args);
  if (kwargs && PyDict_Size(kwargs)) {
    PyErr_Format(PyExc_TypeError, "%s(): takes positional arguments only", self->e->name);
    return NULL;
  }
  if (nargs != self->n_free) {
    PyErr_Format(PyExc_TypeError, "%s(): expected %d arguments, got %zd", self->e->name,
                 self->n_free, nargs);
    return NULL;
  }
  PyArrayObject *in[MAXIO] = {0};
  PyObject *out[MAXIO] = {0};
  PyObject *ret = NULL;
  for (int i = 0; i < self->n_free; ++i) {
    in[i] = as_input(self, i, PyTuple_GET_ITEM(args, i));
    if (!in[i]) goto done;
    self->arg[i] = (const casadi_real *)PyArray_DATA(in[i]);
  }
  double scalar[MAXIO];
  for (int j = 0; j < self->n_out; ++j) {
    casadi_int r = self->rows_out[j], c = self->cols_out[j];
    if (r == 1 && c == 1) {
      self->res[j] = &scalar[j];
      continue;
    }
    npy_intp dims[2] = {r, c};
    out[j] = c == 1 ? PyArray_SimpleNew(1, dims, NPY_DOUBLE)
                    : PyArray_EMPTY(2, dims, NPY_DOUBLE, 1 /* column-major, as CasADi */);
    if (!out[j]) goto done;
    self->res[j] = (casadi_real *)PyArray_DATA((PyArrayObject *)out[j]);
  }
  if (self->e->eval(self->arg, self->res, self->iw, self->w, 0)) {
    PyErr_Format(PyExc_RuntimeError, "%s(): evaluation failed", self->e->name);
    goto done;
  }
  for (int j = 0; j < self->n_out; ++j)
    if (!out[j]) out[j] = PyFloat_FromDouble(scalar[j]);
  ret = take_outputs(out, self->n_out);
done:
  for (int i = 0; i < MAXIO; ++i) {
    Py_XDECREF(in[i]);
    Py_XDECREF(out[i]);
  }
  return ret;
}

/* f.map(*arrays): evaluate over N rows; input i is an (N, size_i) float64 array (any
 * contiguous layout NumPy can give), output j comes back as (N, cols_j, rows_j) in C order,
 * i.e. each row's column-major block (for a column vector: (N, rows_j)). Finite checks
 * as for a call, naming the row. */
static PyObject *Func_map(FuncObject *self, PyObject *args) {
  Py_ssize_t nargs = PyTuple_GET_SIZE(args);
  if (nargs != self->n_free) {
    PyErr_Format(PyExc_TypeError, "%s.map(): expected %d arrays, got %zd", self->e->name,
                 self->n_free, nargs);
    return NULL;
  }
  PyArrayObject *in[MAXIO] = {0};
  PyObject *out[MAXIO] = {0}, *ret = NULL;
  npy_intp N = -1;
  for (int i = 0; i < self->n_free; ++i) {
    in[i] = (PyArrayObject *)PyArray_FROMANY(PyTuple_GET_ITEM(args, i), NPY_DOUBLE, 1, 2,
                                             NPY_ARRAY_IN_ARRAY);
    casadi_int size = self->rows_in[i] * self->cols_in[i];
    if (!in[i] || PyArray_DIM(in[i], 0) != (N < 0 ? PyArray_DIM(in[i], 0) : N) ||
        PyArray_SIZE(in[i]) != PyArray_DIM(in[i], 0) * size) {
      PyErr_Clear();
      PyErr_Format(PyExc_ValueError, "%s.map(): %s must be an array of shape (N, %lld) with the "
                   "same N for every input", self->e->name, self->e->name_in(i), (long long)size);
      goto done;
    }
    N = PyArray_DIM(in[i], 0);
    const double *d = (const double *)PyArray_DATA(in[i]);
    for (npy_intp k = 0; k < N * size; ++k)
      if (!isfinite(d[k])) {
        PyErr_Format(PyExc_ValueError, "%s.map(): %s[%zd] is not finite", self->e->name,
                     self->e->name_in(i), (Py_ssize_t)(k / size));
        goto done;
      }
  }
  if (N < 0) N = 0;
  for (int j = 0; j < self->n_out; ++j) {
    int col = self->cols_out[j] == 1;
    npy_intp dims[3] = {N, col ? self->rows_out[j] : self->cols_out[j], self->rows_out[j]};
    out[j] = PyArray_SimpleNew(col ? 2 : 3, dims, NPY_DOUBLE);
    if (!out[j]) goto done;
  }
  for (npy_intp k = 0; k < N; ++k) {
    for (int i = 0; i < self->n_free; ++i)
      self->arg[i] = (const double *)PyArray_DATA(in[i]) + k * self->rows_in[i] * self->cols_in[i];
    for (int j = 0; j < self->n_out; ++j)
      self->res[j] = (double *)PyArray_DATA((PyArrayObject *)out[j]) +
                     k * self->rows_out[j] * self->cols_out[j];
    if (self->e->eval(self->arg, self->res, self->iw, self->w, 0)) {
      PyErr_Format(PyExc_RuntimeError, "%s.map(): evaluation failed", self->e->name);
      goto done;
    }
  }
  ret = take_outputs(out, self->n_out);
done:
  for (int i = 0; i < MAXIO; ++i) {
    Py_XDECREF(in[i]);
    Py_XDECREF(out[i]);
  }
  return ret;
}

static PyMethodDef Func_methods[] = {
    {"map", (PyCFunction)Func_map, METH_VARARGS, "evaluate over the rows of (N, size) arrays"},
    {NULL, NULL, 0, NULL}};

static PyTypeObject FuncType = {
    PyVarObject_HEAD_INIT(NULL, 0).tp_name = NSCTRL_MODNAME ".Func",
    .tp_basicsize = sizeof(FuncObject),
    .tp_dealloc = (destructor)Func_dealloc,
    .tp_call = (ternaryfunc)Func_call,
    .tp_flags = Py_TPFLAGS_DEFAULT,
    .tp_methods = Func_methods,
    .tp_doc = "A generated function with its trailing inputs bound: f(*free_inputs).",
};

static int setup_work(const nsctrl_entry *e, casadi_int **iw, casadi_real **w) {
  casadi_int sz_arg, sz_res, sz_iw, sz_w;
  e->work(&sz_arg, &sz_res, &sz_iw, &sz_w);
  if (sz_arg > MAXIO * 4 || sz_res > MAXIO * 4) {
    PyErr_Format(PyExc_RuntimeError, "%s: too many work arguments", e->name);
    return -1;
  }
  *iw = PyMem_Calloc(sz_iw + 1, sizeof(casadi_int));
  *w = PyMem_Calloc(sz_w + 1, sizeof(casadi_real));
  if (!*iw || !*w) {
    PyErr_NoMemory();
    return -1;
  }
  return 0;
}

/* function(name, *bound_trailing_inputs) -> Func */
static PyObject *mod_function(PyObject *mod, PyObject *args) {
  Py_ssize_t nargs = PyTuple_GET_SIZE(args);
  if (nargs < 1 || !PyUnicode_Check(PyTuple_GET_ITEM(args, 0))) {
    PyErr_SetString(PyExc_TypeError, "function(name, *bound)");
    return NULL;
  }
  const char *name = PyUnicode_AsUTF8(PyTuple_GET_ITEM(args, 0));
  const nsctrl_entry *e = find_entry(name);
  if (!e) {
    PyErr_Format(PyExc_KeyError, "no generated function %s", name);
    return NULL;
  }
  FuncObject *f = PyObject_New(FuncObject, &FuncType);
  if (!f) return NULL;
  memset((char *)f + sizeof(PyObject), 0, sizeof(FuncObject) - sizeof(PyObject));
  f->e = e;
  f->n_in = (int)e->n_in();
  f->n_out = (int)e->n_out();
  int nb = (int)nargs - 1;
  f->n_free = f->n_in - nb;
  if (f->n_in > MAXIO || f->n_out > MAXIO || f->n_free < 0) {
    PyErr_Format(PyExc_TypeError, "%s: cannot bind %d of %d inputs", name, nb, f->n_in);
    Py_DECREF(f);
    return NULL;
  }
  for (int i = 0; i < f->n_in; ++i) {
    if (!dense(e->sparsity_in(i))) {
      PyErr_Format(PyExc_RuntimeError, "%s: input %d is not dense", name, i);
      Py_DECREF(f);
      return NULL;
    }
    shape_of(e->sparsity_in(i), &f->rows_in[i], &f->cols_in[i]);
  }
  for (int j = 0; j < f->n_out; ++j) {
    if (!dense(e->sparsity_out(j))) {
      PyErr_Format(PyExc_RuntimeError, "%s: output %d is not dense", name, j);
      Py_DECREF(f);
      return NULL;
    }
    shape_of(e->sparsity_out(j), &f->rows_out[j], &f->cols_out[j]);
  }
  if (setup_work(e, &f->iw, &f->w)) {
    Py_DECREF(f);
    return NULL;
  }
  for (int b = 0; b < nb; ++b) {
    int i = f->n_free + b;
    PyArrayObject *a = as_input(f, i, PyTuple_GET_ITEM(args, 1 + b));
    if (!a) {
      Py_DECREF(f);
      return NULL;
    }
    f->bound[b] = (PyObject *)a;
    f->arg[i] = (const casadi_real *)PyArray_DATA(a);
  }
  return (PyObject *)f;
}

/* ---- the closed loop ------------------------------------------------------------- */
/* what: name of the argument; a name ending in '!' (not shown) marks an array written to */
static int check_vec(PyObject *o, npy_intp size, const char *what, double **data) {
  size_t len = strlen(what);
  int out = len && what[len - 1] == '!';
  if (!PyArray_Check(o) || PyArray_TYPE((PyArrayObject *)o) != NPY_DOUBLE ||
      !PyArray_IS_C_CONTIGUOUS((PyArrayObject *)o) ||
      (out && !PyArray_ISWRITEABLE((PyArrayObject *)o)) || PyArray_SIZE((PyArrayObject *)o) < size) {
    PyErr_Format(PyExc_TypeError, "simulate: %.*s must be a %sC-contiguous float64 array "
                 "of at least %zd entries", (int)(len - out), what, out ? "writable " : "",
                 (Py_ssize_t)size);
    return -1;
  }
  *data = (double *)PyArray_DATA((PyArrayObject *)o);
  return 0;
}

/* Position of the input (out = 0) or output (out = 1) called `name` of a generated
 * function, from the names the generated code carries (the manifest records the same
 * interface): nothing here assumes an argument order. -1 and a KeyError if absent. */
static int io_index(const nsctrl_entry *e, const char *name, int out) {
  casadi_int k = out ? e->n_out() : e->n_in();
  for (casadi_int i = 0; i < k; ++i)
    if (strcmp(out ? e->name_out(i) : e->name_in(i), name) == 0) return (int)i;
  PyErr_Format(PyExc_KeyError, "%s has no %s named %s", e->name, out ? "output" : "input", name);
  return -1;
}

/* Rows of input (out = 0) or output (out = 1) number i of e (a column vector). */
static casadi_int io_rows(const nsctrl_entry *e, int i, int out) {
  return (out ? e->sparsity_out(i) : e->sparsity_in(i))[0];
}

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

/* simulate(ctrl_name, k0, k1, n_periods, substeps, Ts, record_every, dq_limit, cond_stop,
 *          cond_index, limit_stop, seed, q, dq, s, p_plant, p_ctrl, c, r, quantum, q_lower,
 *          q_upper, d, q_std, dq_std, rec_t, rec_q, rec_dq, rec_tau, rec_s, rec_y, rec_qm,
 *          rec_dqm) -> (status, k)
 *
 * The plant is driven by tau + tau_ext, tau_ext = disturbance(t_k, q_k, p_plant, d) held over
 * the period. The controller sees q + q_std N(0,1) (then quantised) and dq + dq_std N(0,1),
 * seeded by `seed` per period and joint; with noise (any std > 0) those measurements are
 * recorded in rec_qm, rec_dqm (otherwise these may be empty).
 *
 * Runs sampling instants k = k0 .. k1-1 (and k = n_periods itself when k1 > n_periods:
 * controller evaluated and recorded, no integration). q, dq, s are updated in place.
 * r is the command: one row (a constant command) or one row per instant k0, k0 + 1, ...
 * (a moving command, evaluated by the caller for this chunk).
 * At instant k the controller <ctrl_name>_step maps (t, quantised q, dq, s, r, p, c) to
 * (tau, s_next, y); the plant rk4 maps (q, dq, tau, dt, p) to (q_next, dq_next) (arguments
 * found by name). Samples with k % record_every == 0 or k == n_periods are recorded at
 * row r = ceil(k / record_every).
 * status: 0 ok, 1 non-finite state, 2 |dq| above dq_limit, 3 cond(J J^T) (entry cond_index
 * of y) above cond_stop, 4 a joint outside [q_lower, q_upper] (only when limit_stop);
 * k: the instant reached. */
static PyObject *mod_simulate(PyObject *mod, PyObject *args) {
  const char *cname;
  long long k0, k1, n_periods, substeps, record_every, cond_index;
  unsigned long long seed;
  int limit_stop;
  double Ts, dq_limit, cond_stop;
  PyObject *oq, *odq, *os, *opp, *opc, *oc, *or_, *oquant, *olo, *ohi, *od, *oqs, *odqs, *ot, *orq,
      *ordq, *ortau, *ors, *ory, *orqm, *ordqm;
  if (!PyArg_ParseTuple(args, "sLLLLdLddLpKOOOOOOOOOOOOOOOOOOOOO", &cname, &k0, &k1, &n_periods,
                        &substeps, &Ts, &record_every, &dq_limit, &cond_stop, &cond_index,
                        &limit_stop, &seed, &oq, &odq, &os, &opp, &opc, &oc, &or_, &oquant, &olo, &ohi,
                        &od, &oqs, &odqs, &ot, &orq, &ordq, &ortau, &ors, &ory, &orqm, &ordqm))
    return NULL;
  char step_name[64], rk_name[] = "rk4";
  snprintf(step_name, sizeof step_name, "%s_step", cname);
  const nsctrl_entry *ctrl = find_entry(step_name), *rk4 = find_entry(rk_name),
                     *dist = find_entry("disturbance");
  if (!ctrl || !rk4 || !dist) {
    PyErr_Format(PyExc_KeyError, "no generated controller %s (or plant, or disturbance)", step_name);
    return NULL;
  }
  int ci_t = io_index(ctrl, "t", 0), ci_q = io_index(ctrl, "q", 0), ci_dq = io_index(ctrl, "dq", 0),
      ci_s = io_index(ctrl, "s", 0), ci_r = io_index(ctrl, "r", 0), ci_p = io_index(ctrl, "p", 0), ci_c = io_index(ctrl, "c", 0),
      co_tau = io_index(ctrl, "tau", 1), co_s = io_index(ctrl, "s_next", 1),
      co_y = io_index(ctrl, "y", 1), pi_q = io_index(rk4, "q", 0), pi_dq = io_index(rk4, "dq", 0),
      pi_tau = io_index(rk4, "tau", 0), pi_dt = io_index(rk4, "dt", 0), pi_p = io_index(rk4, "p", 0),
      po_q = io_index(rk4, "q_next", 1), po_dq = io_index(rk4, "dq_next", 1),
      di_t = io_index(dist, "t", 0), di_q = io_index(dist, "q", 0), di_p = io_index(dist, "p", 0),
      di_d = io_index(dist, "d", 0), do_tau = io_index(dist, "tau_ext", 1);
  if (PyErr_Occurred()) return NULL;
  casadi_int nd = io_rows(dist, di_d, 0);
  casadi_int n = io_rows(rk4, pi_q, 0);
  casadi_int ns = io_rows(ctrl, ci_s, 0), ny = io_rows(ctrl, co_y, 1);
  casadi_int np = io_rows(rk4, pi_p, 0), nc = io_rows(ctrl, ci_c, 0), nr = io_rows(ctrl, ci_r, 0);
  if (cond_index < 0 || cond_index >= ny) {
    PyErr_Format(PyExc_ValueError, "simulate: cond_index %lld outside y (%lld entries)",
                 cond_index, (long long)ny);
    return NULL;
  }
  long long n_rec = n_periods / record_every + 1 + (n_periods % record_every != 0);
  double *q, *dq, *s, *pp, *pc, *c, *rr, *quant, *lo, *hi, *dd, *qs, *dqs, *rt, *rq, *rdq, *rtau, *rs,
      *ry, *rqm = NULL, *rdqm = NULL;
  if (check_vec(oq, n, "q!", &q) || check_vec(odq, n, "dq!", &dq) || check_vec(os, ns, "s!", &s) ||
      check_vec(opp, np, "p_plant", &pp) || check_vec(opc, np, "p_ctrl", &pc) ||
      check_vec(oc, nc, "c", &c) || check_vec(or_, nr, "r", &rr) || check_vec(oquant, n, "quantum", &quant) ||
      check_vec(olo, n, "q_lower", &lo) || check_vec(ohi, n, "q_upper", &hi) ||
      check_vec(od, nd, "d", &dd) || check_vec(oqs, n, "q_std", &qs) ||
      check_vec(odqs, n, "dq_std", &dqs) ||
      check_vec(ot, n_rec, "rec_t!", &rt) || check_vec(orq, n_rec * n, "rec_q!", &rq) ||
      check_vec(ordq, n_rec * n, "rec_dq!", &rdq) || check_vec(ortau, n_rec * n, "rec_tau!", &rtau) ||
      check_vec(ors, n_rec * ns, "rec_s!", &rs) || check_vec(ory, n_rec * ny, "rec_y!", &ry))
    return NULL;
  long long k_stop = k1 > n_periods ? n_periods : k1 - 1;
  casadi_int r_stride = PyArray_SIZE((PyArrayObject *)or_) == nr ? 0 : nr; /* 0: constant */
  if (r_stride && check_vec(or_, (k_stop - k0 + 1) * nr, "r (one row per instant)", &rr)) return NULL;
  int noisy = 0;
  for (casadi_int i = 0; i < n; ++i) noisy |= qs[i] > 0 || dqs[i] > 0;
  if (noisy && (check_vec(orqm, n_rec * n, "rec_qm!", &rqm) || check_vec(ordqm, n_rec * n, "rec_dqm!", &rdqm)))
    return NULL;
  double qm[64], dqm[64], tau[64], tau_ext[64], tau_p[64], s_next[256], y[256], q_next[64],
      dq_next[64], t, h = Ts / substeps;
  if (n > 64 || ns > 256 || ny > 256) {
    PyErr_SetString(PyExc_RuntimeError, "simulate: dimensions too large");
    return NULL;
  }
  casadi_int *iw_c, *iw_p, *iw_d;
  casadi_real *w_c, *w_p, *w_d;
  if (setup_work(ctrl, &iw_c, &w_c)) return NULL;
  if (setup_work(rk4, &iw_p, &w_p)) return NULL;
  if (setup_work(dist, &iw_d, &w_d)) return NULL;
  const casadi_real *carg[MAXIO * 4] = {0}, *parg[MAXIO * 4] = {0}, *darg[MAXIO * 4] = {0};
  casadi_real *cres[MAXIO * 4] = {0}, *pres[MAXIO * 4] = {0}, *dres[MAXIO * 4] = {0};
  carg[ci_t] = &t, carg[ci_q] = qm, carg[ci_dq] = dqm, carg[ci_s] = s, carg[ci_p] = pc, carg[ci_c] = c;
  cres[co_tau] = tau, cres[co_s] = s_next, cres[co_y] = y;
  parg[pi_q] = q, parg[pi_dq] = dq, parg[pi_tau] = tau_p, parg[pi_dt] = &h, parg[pi_p] = pp;
  pres[po_q] = q_next, pres[po_dq] = dq_next;
  darg[di_t] = &t, darg[di_q] = q, darg[di_p] = pp, darg[di_d] = dd, dres[do_tau] = tau_ext;
  int status = 0;
  long long k = k0;
  Py_BEGIN_ALLOW_THREADS
  for (k = k0; k <= k_stop; ++k) {
    t = (double)k * Ts;
    for (casadi_int i = 0; i < n; ++i) {
      double qn = q[i], dqn = dq[i];
      if (noisy) {
        qn += qs[i] * gauss(seed, k, 2 * i);
        dqn += dqs[i] * gauss(seed, k, 2 * i + 1);
      }
      qm[i] = quant[i] > 0 ? quant[i] * nearbyint(qn / quant[i]) : qn;
      dqm[i] = dqn;
    }
    carg[ci_r] = rr + (k - k0) * r_stride;
    ctrl->eval(carg, cres, iw_c, w_c, 0);
    if (y[cond_index] > cond_stop) {
      status = 3;
      break;
    }
    if (k % record_every == 0 || k == n_periods) {
      long long r = k / record_every + (k % record_every != 0);
      rt[r] = t;
      memcpy(rq + r * n, q, n * sizeof(double));
      memcpy(rdq + r * n, dq, n * sizeof(double));
      memcpy(rtau + r * n, tau, n * sizeof(double));
      memcpy(rs + r * ns, s, ns * sizeof(double));
      memcpy(ry + r * ny, y, ny * sizeof(double));
      if (noisy) {
        memcpy(rqm + r * n, qm, n * sizeof(double));
        memcpy(rdqm + r * n, dqm, n * sizeof(double));
      }
    }
    if (k == n_periods) {
      k = n_periods + 1;
      break;
    }
    dist->eval(darg, dres, iw_d, w_d, 0);
    for (casadi_int i = 0; i < n; ++i) tau_p[i] = tau[i] + tau_ext[i];
    for (long long j = 0; j < substeps; ++j) {
      rk4->eval(parg, pres, iw_p, w_p, 0);
      memcpy(q, q_next, n * sizeof(double));
      memcpy(dq, dq_next, n * sizeof(double));
    }
    memcpy(s, s_next, ns * sizeof(double));
    for (casadi_int i = 0; i < n; ++i) {
      if (!isfinite(q[i]) || !isfinite(dq[i])) status = 1;
      else if (fabs(dq[i]) > dq_limit) status = 2;
      else if (limit_stop && (q[i] < lo[i] || q[i] > hi[i]) && !status) status = 4;
    }
    if (status) {
      ++k;
      break;
    }
  }
  Py_END_ALLOW_THREADS
  PyMem_Free(iw_c);
  PyMem_Free(w_c);
  PyMem_Free(iw_p);
  PyMem_Free(w_p);
  PyMem_Free(iw_d);
  PyMem_Free(w_d);
  return Py_BuildValue("iL", status, k);
}

/* integrate(name, n_steps, dt, x, p, c, rec_x, rec_y) -> (status, k)
 *
 * A continuous closed loop with state x: at steps k = 0 .. n_steps records x and
 * y = <name>_out(x, p, c), and advances x by <name>_rk4(x, dt, p, c) for k < n_steps.
 * status: 0 ok, 1 non-finite state; k: the step reached. Every step is recorded. */
static PyObject *mod_integrate(PyObject *mod, PyObject *args) {
  const char *name;
  long long n_steps;
  double dt;
  PyObject *ox, *op, *oc, *orx, *ory;
  if (!PyArg_ParseTuple(args, "sLdOOOOO", &name, &n_steps, &dt, &ox, &op, &oc, &orx, &ory))
    return NULL;
  char rk_name[64], out_name[64];
  snprintf(rk_name, sizeof rk_name, "%s_rk4", name);
  snprintf(out_name, sizeof out_name, "%s_out", name);
  const nsctrl_entry *rk = find_entry(rk_name), *out = find_entry(out_name);
  if (!rk || !out) {
    PyErr_Format(PyExc_KeyError, "no generated closed loop %s", name);
    return NULL;
  }
  int ri_x = io_index(rk, "x", 0), ri_dt = io_index(rk, "dt", 0), ri_p = io_index(rk, "p", 0),
      ri_c = io_index(rk, "c", 0), ro_x = io_index(rk, "x_next", 1), oi_x = io_index(out, "x", 0),
      oi_p = io_index(out, "p", 0), oi_c = io_index(out, "c", 0), oo_y = io_index(out, "y", 1);
  if (PyErr_Occurred()) return NULL;
  casadi_int nx = io_rows(rk, ri_x, 0), np = io_rows(rk, ri_p, 0), nc = io_rows(rk, ri_c, 0);
  casadi_int ny = io_rows(out, oo_y, 1);
  double *x, *p, *c, *rx, *ry;
  if (check_vec(ox, nx, "x!", &x) || check_vec(op, np, "p", &p) || check_vec(oc, nc, "c", &c) ||
      check_vec(orx, (n_steps + 1) * nx, "rec_x!", &rx) ||
      check_vec(ory, (n_steps + 1) * ny, "rec_y!", &ry))
    return NULL;
  casadi_int *iw_r, *iw_o;
  casadi_real *w_r, *w_o;
  if (setup_work(rk, &iw_r, &w_r) || setup_work(out, &iw_o, &w_o)) return NULL;
  double *x_next = PyMem_Calloc(nx, sizeof(double));
  if (!x_next) return PyErr_NoMemory();
  const casadi_real *rarg[MAXIO * 4] = {0}, *oarg[MAXIO * 4] = {0};
  casadi_real *rres[MAXIO * 4] = {0}, *ores[MAXIO * 4] = {0};
  rarg[ri_x] = x, rarg[ri_dt] = &dt, rarg[ri_p] = p, rarg[ri_c] = c, rres[ro_x] = x_next;
  oarg[oi_x] = x, oarg[oi_p] = p, oarg[oi_c] = c;
  int status = 0;
  long long k;
  Py_BEGIN_ALLOW_THREADS
  for (k = 0; k <= n_steps; ++k) {
    ores[oo_y] = ry + k * ny;
    out->eval(oarg, ores, iw_o, w_o, 0);
    memcpy(rx + k * nx, x, nx * sizeof(double));
    if (k == n_steps) break;
    rk->eval(rarg, rres, iw_r, w_r, 0);
    memcpy(x, x_next, nx * sizeof(double));
    for (casadi_int i = 0; i < nx; ++i)
      if (!isfinite(x[i])) status = 1;
    if (status) {
      ++k;
      break;
    }
  }
  Py_END_ALLOW_THREADS
  PyMem_Free(x_next);
  PyMem_Free(iw_r);
  PyMem_Free(w_r);
  PyMem_Free(iw_o);
  PyMem_Free(w_o);
  return Py_BuildValue("iL", status, k);
}

static PyObject *mod_names(PyObject *mod, PyObject *noargs) {
  PyObject *l = PyList_New(0);
  for (const nsctrl_entry *e = NSCTRL_REGISTRY; e->name; ++e) {
    PyObject *s = PyUnicode_FromString(e->name);
    PyList_Append(l, s);
    Py_DECREF(s);
  }
  return l;
}

static PyMethodDef methods[] = {
    {"function", mod_function, METH_VARARGS, "function(name, *bound) -> Func"},
    {"simulate", mod_simulate, METH_VARARGS, "closed-loop simulation in C (see module.c)"},
    {"integrate", mod_integrate, METH_VARARGS, "continuous closed loop by RK4 in C"},
    {"names", mod_names, METH_NOARGS, "names of the generated functions"},
    {NULL, NULL, 0, NULL}};

static struct PyModuleDef moddef = {PyModuleDef_HEAD_INIT, NSCTRL_MODNAME,
                                    "nsctrl generated model and controllers", -1, methods};

PyMODINIT_FUNC NSCTRL_MODINIT(void) {
  import_array();
  if (PyType_Ready(&FuncType) < 0) return NULL;
  PyObject *m = PyModule_Create(&moddef);
  if (!m) return NULL;
  Py_INCREF(&FuncType);
  PyModule_AddObject(m, "Func", (PyObject *)&FuncType);
  return m;
}
