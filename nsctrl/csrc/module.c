/* nsctrl's CPython extension: thin, allocation-free calls into the CasADi-generated
 * functions; the closed-loop simulation loop (controller + RK4 plant) is in loop.c.
 *
 * Hand-written, generic over the model: compiled once per generated library with
 *   -DNSCTRL_REGISTRY=nsctrl_<id>_registry -DNSCTRL_MODINIT=PyInit__nsctrl_<id>
 *   -DNSCTRL_MODNAME=\"_nsctrl_<id>\"
 * together with loop.c, cycle.c, awake.c, command.c, generated/nsctrl_<id>.c and generated/nsctrl_<id>_registry.c.
 */
#define NSCTRL_IMPORT_ARRAY
#include "nsctrl_module.h"
#include <math.h>
#include <string.h>

extern const nsctrl_entry NSCTRL_REGISTRY[];

const nsctrl_entry *nsctrl_find_entry(const char *name) {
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

int nsctrl_setup_work(const nsctrl_entry *e, casadi_int **iw, casadi_real **w) {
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
  const nsctrl_entry *e = nsctrl_find_entry(name);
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
  if (nsctrl_setup_work(e, &f->iw, &f->w)) {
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
    {"simulate", (PyCFunction)(void (*)(void))nsctrl_simulate, METH_VARARGS | METH_KEYWORDS,
     "closed-loop simulation in C, fields by keyword (see module.c)"},
    {"integrate", (PyCFunction)(void (*)(void))nsctrl_integrate, METH_VARARGS | METH_KEYWORDS,
     "continuous closed loop by RK4 in C, fields by keyword (see module.c)"},
    {"cycle", (PyCFunction)(void (*)(void))nsctrl_cycle, METH_VARARGS | METH_KEYWORDS,
     "one Franka torque-loop cycle in C, fields by keyword (see cycle.c)"},
    {"awake", (PyCFunction)nsctrl_awake, METH_NOARGS,
     "the calling thread's core kept out of idle until stop() (see awake.c)"},
    {"command", (PyCFunction)(void (*)(void))nsctrl_command_rows, METH_VARARGS | METH_KEYWORDS,
     "rows of the command r from its table, fields by keyword (see command.c)"},
    {"command_table", (PyCFunction)(void (*)(void))nsctrl_command_table,
     METH_VARARGS | METH_KEYWORDS,
     "a command table read and checked once, called as table(t, r) (see command.c)"},
    {"names", mod_names, METH_NOARGS, "names of the generated functions"},
    {NULL, NULL, 0, NULL}};

static struct PyModuleDef moddef = {PyModuleDef_HEAD_INIT, NSCTRL_MODNAME,
                                    "nsctrl generated model and controllers", -1, methods};

PyMODINIT_FUNC NSCTRL_MODINIT(void) {
  import_array();
  if (PyType_Ready(&FuncType) < 0 || nsctrl_cycle_ready() < 0 || nsctrl_awake_ready() < 0 ||
      nsctrl_command_ready() < 0) return NULL;
  PyObject *m = PyModule_Create(&moddef);
  if (!m) return NULL;
  Py_INCREF(&FuncType);
  PyModule_AddObject(m, "Func", (PyObject *)&FuncType);
  return m;
}
