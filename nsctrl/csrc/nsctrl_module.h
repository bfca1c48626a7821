/* Shared by nsctrl's hand-written C files, compiled into one extension per model:
 * module.c (the generated functions as Python callables, the module), loop.c (the
 * closed loops simulate and integrate), cycle.c (the Franka torque-loop cycle), awake.c
 * (its core kept awake) and command.c (the moving command r). */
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
/* The command table (command.c, written by nsctrl/trajectory/table.py): up to
 * NSCTRL_MAX_PIECES pieces, each a piecewise polynomial of N segments (knots t, d
 * coordinates) written into r at the offsets off (position, rate, acceleration, anchor). */
#define NSCTRL_MAX_PIECES 8
typedef struct {
  int kind, N, d, seg, off[4];
  const double *t, *coef, *Ra;
} nsctrl_piece;
typedef struct {
  int n;
  nsctrl_piece piece[NSCTRL_MAX_PIECES];
} nsctrl_command;
/* Read the table (its data stays the caller's) for a command of nr entries; -1 and a
 * Python error naming fname if it is malformed. */
int nsctrl_command_open(nsctrl_command *cmd, PyObject *table, casadi_int nr, const char *fname);
/* Write the moving parts of r at time t (s); the other entries are left as they are. */
void nsctrl_command_eval(nsctrl_command *cmd, double t, double *r);
/* command(*, command, t, r): rows of r at the times t (command.c), fields by keyword. */
PyObject *nsctrl_command_rows(PyObject *mod, PyObject *args, PyObject *kw);
/* command_table(*, command, size): the table copied and checked once, a CommandTable
 * called as table(t, r) (command.c); its type's set-up. */
PyObject *nsctrl_command_table(PyObject *mod, PyObject *args, PyObject *kw);
int nsctrl_command_ready(void);
/* The Franka torque-loop cycle (cycle.c): its constructor and its type's set-up. */
PyObject *nsctrl_cycle(PyObject *mod, PyObject *args, PyObject *kw);
int nsctrl_cycle_ready(void);
/* The loop's core kept out of idle while it runs (awake.c): the constructor, the type's set-up. */
PyObject *nsctrl_awake(PyObject *mod, PyObject *noargs);
int nsctrl_awake_ready(void);

#endif
