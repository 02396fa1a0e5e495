/* Layer registry and the option getters shared by the layer constructors. */
#include "nn/hfc_nn_layer.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/hfc_error.h"

typedef struct {
  const char *kind;
  int (*create)(hfc_nn_layer_args *a, hfc_nn_layer *out);
} kind_entry;

static const kind_entry g_kinds[] = {
    {"conv", hfc__nn_conv_create},
    {"bn", hfc__nn_bn_create},
    {"gn", hfc__nn_gn_create},
    {"relu", hfc__nn_relu_create},
    {"leakyrelu", hfc__nn_leakyrelu_create},
    {"elu", hfc__nn_elu_create},
    {"maxpool", hfc__nn_maxpool_create},
    {"avgpool", hfc__nn_avgpool_create},
    {"gap", hfc__nn_gap_create},
    {"upsample", hfc__nn_upsample_create},
    {"linear", hfc__nn_linear_create},
    {"add", hfc__nn_add_create},
    {"concat", hfc__nn_concat_create},
    {"flatten", hfc__nn_flatten_create},
};
#define N_KINDS ((int)(sizeof g_kinds / sizeof g_kinds[0]))

const char *const *hfc_nn_layer_kinds(void) {
  static const char *names[N_KINDS + 1];
  if (!names[0])
    for (int i = 0; i < N_KINDS; i++) names[i] = g_kinds[i].kind;
  return names;
}

int hfc_nn_layer_create(const char *kind, hfc_nn_layer_args *a, hfc_nn_layer *out) {
  memset(out, 0, sizeof *out);
  for (int i = 0; i < N_KINDS; i++) {
    if (strcmp(kind, g_kinds[i].kind) != 0) continue;
    int rc = g_kinds[i].create(a, out);
    if (rc < 0) return rc;
    for (int k = 0; k < a->n_opts; k++) {
      if (!a->opts[k].used) {
        hfc_nn_layer_free(out);
        return hfc_error_set(HFC_EINVAL, "%s: %s: unknown option '%s'", a->where, kind,
                             a->opts[k].key);
      }
    }
    return HFC_OK;
  }
  return hfc_error_set(HFC_EINVAL, "%s: unknown layer kind '%s'", a->where, kind);
}

void hfc_nn_layer_free(hfc_nn_layer *l) {
  if (!l || !l->ops) return;
  if (l->ops->free) l->ops->free(l->state);
  l->ops = NULL;
  l->state = NULL;
}

static hfc_nn_opt *find_opt(hfc_nn_layer_args *a, const char *key) {
  for (int i = 0; i < a->n_opts; i++) {
    if (strcmp(a->opts[i].key, key) == 0) {
      a->opts[i].used = 1;
      return &a->opts[i];
    }
  }
  return NULL;
}

int hfc__nn_opt_int(hfc_nn_layer_args *a, const char *key, int def, int lo, int hi, int *out) {
  hfc_nn_opt *o = find_opt(a, key);
  if (!o) {
    *out = def;
    return HFC_OK;
  }
  char *end;
  errno = 0;
  long v = strtol(o->value, &end, 10);
  HFC_RETURN_ERROR_IF(end == o->value || *end || errno, HFC_EINVAL, "%s: %s=%s is not an integer",
                      a->where, key, o->value);
  HFC_RETURN_ERROR_IF(v < lo || v > hi, HFC_EINVAL, "%s: %s=%ld is not in [%d, %d]", a->where, key,
                      v, lo, hi);
  *out = (int)v;
  return HFC_OK;
}

int hfc__nn_opt_float(hfc_nn_layer_args *a, const char *key, float def, float *out) {
  hfc_nn_opt *o = find_opt(a, key);
  if (!o) {
    *out = def;
    return HFC_OK;
  }
  char *end;
  errno = 0;
  double v = strtod(o->value, &end);
  HFC_RETURN_ERROR_IF(end == o->value || *end || errno || !isfinite(v), HFC_EINVAL,
                      "%s: %s=%s is not a finite number", a->where, key, o->value);
  *out = (float)v;
  return HFC_OK;
}

const char *hfc__nn_opt_str(hfc_nn_layer_args *a, const char *key, const char *def) {
  hfc_nn_opt *o = find_opt(a, key);
  return o ? o->value : def;
}

void hfc__nn_param_set(hfc_nn_param *p, const char *name, float *value, float *grad, int ndim,
                       const int *shape, int trainable, int fan_in, int fan_out) {
  memset(p, 0, sizeof *p);
  snprintf(p->name, sizeof p->name, "%s", name);
  p->value = value;
  p->grad = grad;
  p->ndim = ndim;
  p->numel = 1;
  for (int i = 0; i < ndim; i++) {
    p->shape[i] = shape[i];
    p->numel *= (size_t)shape[i];
  }
  p->trainable = trainable;
  p->fan_in = fan_in;
  p->fan_out = fan_out;
}
