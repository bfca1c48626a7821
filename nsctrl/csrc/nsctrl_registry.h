/* Registry of the CasADi-generated functions of one nsctrl library.
 * Hand-written; the tables themselves (generated/nsctrl_n<n>_registry.c) are generated. */
#ifndef NSCTRL_REGISTRY_H
#define NSCTRL_REGISTRY_H

#ifndef casadi_real
#define casadi_real double
#endif
#ifndef casadi_int
#define casadi_int long long int
#endif

typedef struct {
  const char *name; /* without the nsctrl_n<n>_ prefix */
  int (*eval)(const casadi_real **arg, casadi_real **res, casadi_int *iw, casadi_real *w, int mem);
  int (*work)(casadi_int *sz_arg, casadi_int *sz_res, casadi_int *sz_iw, casadi_int *sz_w);
  casadi_int (*n_in)(void);
  casadi_int (*n_out)(void);
  const char *(*name_in)(casadi_int i);
  const char *(*name_out)(casadi_int i);
  const casadi_int *(*sparsity_in)(casadi_int i);
  const casadi_int *(*sparsity_out)(casadi_int i);
} nsctrl_entry;

#endif
