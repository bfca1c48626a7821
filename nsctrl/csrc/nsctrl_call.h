/* Helpers shared by the hand-written C files that call generated functions from loops
 * (loop.c: simulate and integrate; cycle.c: the Franka torque-loop cycle): keyword-only
 * fields, array checks, inputs and outputs found by name, a generated function with its
 * work arrays. Header-only (static inline): each file gets its own copy. */
#ifndef NSCTRL_CALL_H
#define NSCTRL_CALL_H

#include "nsctrl_module.h"
#include <string.h>

/* The loops take their fields by keyword only, so that a call naming a field that is
 * not here, or leaving one out, fails with a TypeError naming it (nsctrl/library.py is
 * the one caller). */
static inline int keywords_only(PyObject *args, PyObject *kw, char **kwlist, const char *fname) {
  if (PyTuple_GET_SIZE(args)) {
    PyErr_Format(PyExc_TypeError, "%s() takes its fields by keyword only (got %zd positional)",
                 fname, PyTuple_GET_SIZE(args));
    return -1;
  }
  PyObject *key, *value;
  Py_ssize_t pos = 0;
  while (kw && PyDict_Next(kw, &pos, &key, &value)) {
    const char *k = PyUnicode_Check(key) ? PyUnicode_AsUTF8(key) : NULL;
    int known = 0;
    for (char **f = kwlist; k && *f && !known; ++f) known = strcmp(*f, k) == 0;
    if (!known) {
      PyErr_Format(PyExc_TypeError, "%s(): unknown field %R", fname, key);
      return -1;
    }
  }
  return 0;
}

/* An array argument `what` of exactly `size` float64 entries, C-contiguous (writable when
 * out): its data in *data, else -1 and a TypeError naming it. */
static inline int check_vec(PyObject *o, npy_intp size, const char *fname, const char *what, int out,
                     double **data) {
  if (!PyArray_Check(o) || PyArray_TYPE((PyArrayObject *)o) != NPY_DOUBLE ||
      !PyArray_IS_C_CONTIGUOUS((PyArrayObject *)o) ||
      (out && !PyArray_ISWRITEABLE((PyArrayObject *)o)) || PyArray_SIZE((PyArrayObject *)o) != size) {
    PyErr_Format(PyExc_TypeError, "%s: %s must be a %sC-contiguous float64 array of %zd entries",
                 fname, what, out ? "writable " : "", (Py_ssize_t)size);
    return -1;
  }
  *data = (double *)PyArray_DATA((PyArrayObject *)o);
  return 0;
}

/* Position of the input (out = 0) or output (out = 1) called `name` of a generated
 * function, from the names the generated code carries (the manifest records the same
 * interface): nothing here assumes an argument order. -1 and a KeyError if absent. */
static inline int io_index(const nsctrl_entry *e, const char *name, int out) {
  casadi_int k = out ? e->n_out() : e->n_in();
  for (casadi_int i = 0; i < k; ++i)
    if (strcmp(out ? e->name_out(i) : e->name_in(i), name) == 0) return (int)i;
  if (!PyErr_Occurred())
    PyErr_Format(PyExc_KeyError, "%s has no %s named %s", e->name, out ? "output" : "input", name);
  return -1;
}

/* Rows of input (out = 0) or output (out = 1) number i of e (a column vector). */
static inline casadi_int io_rows(const nsctrl_entry *e, int i, int out) {
  return (out ? e->sparsity_out(i) : e->sparsity_in(i))[0];
}

/* A generated function with its work arrays and argument pointers. */
typedef struct {
  const nsctrl_entry *e;
  casadi_int *iw;
  casadi_real *w;
  const casadi_real *arg[MAXIO * 4];
  casadi_real *res[MAXIO * 4];
} call_t;

static inline int call_open(call_t *f, const char *name) {
  memset(f, 0, sizeof *f);
  f->e = nsctrl_find_entry(name);
  if (!f->e) {
    PyErr_Format(PyExc_KeyError, "no generated function %s", name);
    return -1;
  }
  return nsctrl_setup_work(f->e, &f->iw, &f->w);
}

static inline void call_close(call_t *f) {
  PyMem_Free(f->iw);
  PyMem_Free(f->w);
  f->iw = NULL;
  f->w = NULL;
}

static inline void call_eval(call_t *f) { f->e->eval(f->arg, f->res, f->iw, f->w, 0); }

#endif
