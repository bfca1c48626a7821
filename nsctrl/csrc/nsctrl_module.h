/* Shared by nsctrl's hand-written C files, compiled into one extension per model:
 * module.c (the generated functions as Python callables, the module), loop.c (the
 * closed loops simulate and integrate) and cycle.c (the Franka torque-loop cycle). */
#ifndef NSCTRL_MODULE_H
#define NSCTRL_MODULE_H

#define PY_SSIZE_T_CLEAN
#include <Python.h>
#define NPY_NO_DEPRECATED_API NPY_1_7_API_VERSION
#define PY_ARRAY_UNIQUE_SYMBOL nsctrl_array_api
#ifndef NSCTRL_IMPORT_ARRAY
#define NO_IMPORT_ARRAY /* import_array() runs once, in module.c */
#endif
#include <numpy/arrayobject.h>
#include "nsctrl_registry.h"

#define MAXIO 8

/* The generated function called `name` (without the prefix), NULL if there is none. */
const nsctrl_entry *nsctrl_find_entry(const char *name);
/* Allocate the work arrays of e; -1 and a Python error on failure. */
int nsctrl_setup_work(const nsctrl_entry *e, casadi_int **iw, casadi_real **w);
/* The closed loops (loop.c): module functions taking their fields by keyword. */
PyObject *nsctrl_simulate(PyObject *mod, PyObject *args, PyObject *kw);
PyObject *nsctrl_integrate(PyObject *mod, PyObject *args, PyObject *kw);
/* The Franka torque-loop cycle (cycle.c): its constructor and its type's set-up. */
PyObject *nsctrl_cycle(PyObject *mod, PyObject *args, PyObject *kw);
int nsctrl_cycle_ready(void);

#endif
