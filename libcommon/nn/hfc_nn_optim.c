/* Optimisers, schedules and clipping; the formulas are in hfc_nn_optim.h. */
#include "nn/hfc_nn_optim.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/hfc_alloc.h"
#include "core/hfc_error.h"
#include "nn/hfc_nn_net.h"

typedef struct {
  char *name;
  float *data;
  size_t n;
  size_t param_idx;
} state_arr;

struct hfc_nn_optim {
  hfc_nn_optim_opts opts;
  hfc_nn_optim_param *params;
  size_t n_params;
  int64_t step;
  /* Per parameter: buf0 (momentum_buffer / exp_avg), buf1 (exp_avg_sq / exp_inf), or NULL. */
  float **buf0, **buf1;
  state_arr *states;
  size_t n_states;
};

hfc_nn_optim_param hfc_nn_optim_param_make(const char *name, float *p, float *g, size_t n) {
  hfc_nn_optim_param q;
  memset(&q, 0, sizeof q);
  q.name = name;
  q.p = p;
  q.g = g;
  q.n = n;
  q.n_dims = 1;
  q.shape[0] = (int64_t)n;
  q.lr_mult = 1.0f;
  q.weight_decay = 1;
  return q;
}

int hfc_nn_optim_params_from_net(hfc_nn_net *net, hfc_nn_optim_param **out, size_t *n) {
  int total = hfc_nn_net_n_params(net);
  hfc_nn_optim_param *q = NULL;
  *out = NULL;
  *n = 0;
  HFC_NEW_ARRAY(q, (size_t)(total > 0 ? total : 1));
  if (!q) return HFC_ENOMEM;
  size_t k = 0;
  for (int i = 0; i < total; i++) {
    hfc_nn_param *p = hfc_nn_net_param(net, i);
    if (!p->value || !p->grad) continue;
    q[k] = hfc_nn_optim_param_make(p->name, p->value, p->grad, p->numel);
    q[k].n_dims = p->ndim;
    for (int d = 0; d < p->ndim; d++) q[k].shape[d] = p->shape[d];
    k++;
  }
  *out = q;
  *n = k;
  return 0;
}

hfc_nn_optim_opts hfc_nn_optim_defaults(hfc_nn_optim_kind kind) {
  hfc_nn_optim_opts o;
  memset(&o, 0, sizeof o);
  o.kind = kind;
  o.lr = kind == HFC_NN_ADAMAX ? 2e-3 : 1e-3;
  o.weight_decay = kind == HFC_NN_ADAMW ? 1e-2 : 0.0;
  o.beta1 = 0.9;
  o.beta2 = 0.999;
  o.eps = 1e-8;
  return o;
}

static const char *const k_kind_names[] = {"sgd", "adam", "adamw", "adamax"};

const char *hfc_nn_optim_kind_name(hfc_nn_optim_kind kind) {
  return (unsigned)kind < 4 ? k_kind_names[kind] : "?";
}

int hfc_nn_optim_kind_parse(const char *s) {
  for (int i = 0; i < 4; i++)
    if (strcmp(s, k_kind_names[i]) == 0) return i;
  return -1;
}

int hfc_nn_optim_opts_check(const hfc_nn_optim_opts *o) {
  HFC_RETURN_ERROR_IF((unsigned)o->kind > HFC_NN_ADAMAX, HFC_EINVAL, "optimiser: unknown kind %d",
                      (int)o->kind);
  HFC_RETURN_ERROR_IF(!(o->lr >= 0) || !isfinite(o->lr), HFC_EINVAL,
                      "optimiser: lr %g must be finite and >= 0", o->lr);
  HFC_RETURN_ERROR_IF(!(o->weight_decay >= 0) || !isfinite(o->weight_decay), HFC_EINVAL,
                      "optimiser: weight_decay %g must be finite and >= 0", o->weight_decay);
  HFC_RETURN_ERROR_IF(!(o->eps >= 0) || !isfinite(o->eps), HFC_EINVAL,
                      "optimiser: eps %g must be finite and >= 0", o->eps);
  if (o->kind == HFC_NN_SGD) {
    HFC_RETURN_ERROR_IF(!(o->momentum >= 0) || !isfinite(o->momentum), HFC_EINVAL,
                        "optimiser: momentum %g must be finite and >= 0", o->momentum);
    HFC_RETURN_ERROR_IF(!isfinite(o->dampening), HFC_EINVAL, "optimiser: dampening %g is not finite",
                        o->dampening);
    HFC_RETURN_ERROR_IF(o->nesterov && (o->momentum <= 0 || o->dampening != 0), HFC_EINVAL,
                        "optimiser: nesterov needs momentum > 0 and dampening 0");
  } else {
    HFC_RETURN_ERROR_IF(!(o->beta1 >= 0 && o->beta1 < 1), HFC_EINVAL,
                        "optimiser: beta1 %g must be in [0, 1)", o->beta1);
    HFC_RETURN_ERROR_IF(!(o->beta2 >= 0 && o->beta2 < 1), HFC_EINVAL,
                        "optimiser: beta2 %g must be in [0, 1)", o->beta2);
  }
  return 0;
}

void hfc_nn_optim_free(hfc_nn_optim *o) {
  if (!o) return;
  for (size_t i = 0; i < o->n_states; i++) {
    free(o->states[i].name);
    free(o->states[i].data);
  }
  free(o->states);
  free(o->buf0);
  free(o->buf1);
  free(o->params);
  free(o);
}

static int add_state(hfc_nn_optim *o, size_t pi, const char *suffix, float **slot) {
  const hfc_nn_optim_param *p = &o->params[pi];
  state_arr *s = &o->states[o->n_states];
  size_t len = strlen(p->name) + strlen(suffix) + 2;
  s->name = hfc_malloc_array(len, 1);
  s->data = hfc_calloc_array(p->n, sizeof(float));
  if (!s->name || !s->data) {
    free(s->name);
    free(s->data);
    return HFC_ENOMEM;
  }
  snprintf(s->name, len, "%s.%s", p->name, suffix);
  s->n = p->n;
  s->param_idx = pi;
  *slot = s->data;
  o->n_states++;
  return 0;
}

static int cmp_str(const void *a, const void *b) {
  return strcmp(*(const char *const *)a, *(const char *const *)b);
}

int hfc_nn_optim_create(const hfc_nn_optim_opts *opts, const hfc_nn_optim_param *params, size_t n_params,
                        hfc_nn_optim **out) {
  int rc = 0;
  hfc_nn_optim *o = NULL;
  const char **names = NULL;
  *out = NULL;
  HFC_FORWARD_IF_ERROR(hfc_nn_optim_opts_check(opts));
  HFC_NEW_ARRAY(names, n_params);
  if (!names) return HFC_ENOMEM;
  for (size_t i = 0; i < n_params; i++) {
    if (!params[i].name || !params[i].name[0] || (params[i].n && (!params[i].p || !params[i].g)))
      HFC_FAIL_GOTO(rc, out_, HFC_EINVAL, "optimiser: parameter %zu has no name or no arrays", i);
    names[i] = params[i].name;
  }
  qsort(names, n_params, sizeof *names, cmp_str);
  for (size_t i = 1; i < n_params; i++)
    if (strcmp(names[i], names[i - 1]) == 0)
      HFC_FAIL_GOTO(rc, out_, HFC_EINVAL, "optimiser: parameter name \"%s\" appears twice", names[i]);
  HFC_NEW_ZEROED(o, 1);
  if (!o) HFC_FAIL_GOTO(rc, out_, HFC_ENOMEM, "optimiser: out of memory");
  o->opts = *opts;
  o->n_params = n_params;
  HFC_NEW_ARRAY(o->params, n_params);
  HFC_NEW_ZEROED(o->buf0, n_params);
  HFC_NEW_ZEROED(o->buf1, n_params);
  HFC_NEW_ZEROED(o->states, 2 * n_params);
  if (!o->params || !o->buf0 || !o->buf1 || !o->states)
    HFC_FAIL_GOTO(rc, out_, HFC_ENOMEM, "optimiser: out of memory");
  memcpy(o->params, params, n_params * sizeof *params);
  for (size_t i = 0; i < n_params; i++) {
    int e = 0;
    switch (opts->kind) {
      case HFC_NN_SGD:
        if (opts->momentum != 0) e = add_state(o, i, "momentum_buffer", &o->buf0[i]);
        break;
      case HFC_NN_ADAM:
      case HFC_NN_ADAMW:
        e = add_state(o, i, "exp_avg", &o->buf0[i]);
        if (!e) e = add_state(o, i, "exp_avg_sq", &o->buf1[i]);
        break;
      case HFC_NN_ADAMAX:
        e = add_state(o, i, "exp_avg", &o->buf0[i]);
        if (!e) e = add_state(o, i, "exp_inf", &o->buf1[i]);
        break;
    }
    if (e) HFC_FAIL_GOTO(rc, out_, HFC_ENOMEM, "optimiser: out of memory");
  }
  *out = o;
  o = NULL;
out_:
  free(names);
  hfc_nn_optim_free(o);
  return rc;
}

static void step_sgd(const hfc_nn_optim_opts *op, float *restrict p, const float *restrict g,
                     float *restrict b, size_t n, float lr, float wd, int first) {
  const float mom = (float)op->momentum, damp1 = (float)(1.0 - op->dampening);
  const int nest = op->nesterov;
#pragma omp parallel for schedule(static) if (n > 65536)
  for (size_t i = 0; i < n; i++) {
    float d = wd != 0.0f ? g[i] + wd * p[i] : g[i];
    if (b) {
      b[i] = first ? d : b[i] * mom + damp1 * d;
      d = nest ? d + mom * b[i] : b[i];
    }
    p[i] = p[i] + (-lr) * d;
  }
}

/* sqrtf never sees a negative value here (v >= 0), so errno handling only blocks the
 * vectorisation of the loop; vector sqrt and division are correctly rounded like the scalar ones,
 * so results are unchanged. */
#if defined(__GNUC__) && !defined(__clang__)
__attribute__((optimize("no-math-errno")))
#endif
static void step_adam(const hfc_nn_optim_opts *op, float *restrict p, const float *restrict g,
                      float *restrict m, float *restrict v, size_t n, double lr, double wd_d,
                      int64_t t) {
  const float wd = (float)wd_d;
  const float b1 = (float)op->beta1, b2 = (float)op->beta2;
  const float omb1 = (float)(1.0 - op->beta1), omb2 = (float)(1.0 - op->beta2);
  const double bc1 = 1.0 - pow(op->beta1, (double)t), bc2 = 1.0 - pow(op->beta2, (double)t);
  const float step_size = (float)(lr / bc1), bc2_sqrt = (float)sqrt(bc2), eps = (float)op->eps;
  const int decoupled = op->kind == HFC_NN_ADAMW;
  const float decay = (float)(1.0 - lr * wd_d); /* Python doubles in PyTorch */
#pragma omp parallel for simd schedule(static) if (n > 65536)
  for (size_t i = 0; i < n; i++) {
    float d = g[i];
    if (decoupled) {
      if (wd != 0.0f) p[i] *= decay;
    } else if (wd != 0.0f) {
      d = d + wd * p[i];
    }
    m[i] = m[i] * b1 + omb1 * d;
    v[i] = v[i] * b2 + omb2 * d * d; /* addcmul_: self + value * t1 * t2, left to right */
    float denom = sqrtf(v[i]) / bc2_sqrt + eps;
    p[i] = p[i] + (-step_size) * m[i] / denom; /* addcdiv_: self + value * t1 / t2 */
  }
}

static void step_adamax(const hfc_nn_optim_opts *op, float *restrict p, const float *restrict g,
                        float *restrict m, float *restrict u, size_t n, double lr, double wd_d,
                        int64_t t) {
  const float wd = (float)wd_d;
  const float b1 = (float)op->beta1, b2 = (float)op->beta2, omb1 = (float)(1.0 - op->beta1);
  const float eps = (float)op->eps;
  const float clr = (float)(lr / (1.0 - pow(op->beta1, (double)t)));
#pragma omp parallel for schedule(static) if (n > 65536)
  for (size_t i = 0; i < n; i++) {
    float d = wd != 0.0f ? g[i] + wd * p[i] : g[i];
    m[i] = m[i] * b1 + omb1 * d;
    float a = u[i] * b2, c = fabsf(d) + eps;
    u[i] = a > c ? a : c;
    p[i] = p[i] + (-clr) * m[i] / u[i];
  }
}

int hfc_nn_optim_step(hfc_nn_optim *o, double lr) {
  HFC_RETURN_ERROR_IF(!(lr >= 0) || !isfinite(lr), HFC_EINVAL, "optimiser: lr %g must be >= 0", lr);
  int64_t t = o->step + 1;
  for (size_t i = 0; i < o->n_params; i++) {
    const hfc_nn_optim_param *q = &o->params[i];
    double plr = lr * (double)q->lr_mult;
    double wd = q->weight_decay ? o->opts.weight_decay : 0.0;
    switch (o->opts.kind) {
      case HFC_NN_SGD: step_sgd(&o->opts, q->p, q->g, o->buf0[i], q->n, (float)plr, (float)wd, t == 1); break;
      case HFC_NN_ADAM:
      case HFC_NN_ADAMW: step_adam(&o->opts, q->p, q->g, o->buf0[i], o->buf1[i], q->n, plr, wd, t); break;
      case HFC_NN_ADAMAX: step_adamax(&o->opts, q->p, q->g, o->buf0[i], o->buf1[i], q->n, plr, wd, t); break;
    }
  }
  o->step = t;
  return 0;
}

int64_t hfc_nn_optim_step_count(const hfc_nn_optim *o) { return o->step; }
void hfc_nn_optim_set_step_count(hfc_nn_optim *o, int64_t step) { o->step = step < 0 ? 0 : step; }
const hfc_nn_optim_opts *hfc_nn_optim_get_opts(const hfc_nn_optim *o) { return &o->opts; }
const hfc_nn_optim_param *hfc_nn_optim_get_params(const hfc_nn_optim *o, size_t *n) {
  *n = o->n_params;
  return o->params;
}

int hfc_nn_optim_set_opts(hfc_nn_optim *o, const hfc_nn_optim_opts *opts) {
  HFC_RETURN_ERROR_IF(opts->kind != o->opts.kind, HFC_EMISMATCH,
                      "optimiser: cannot change %s into %s", hfc_nn_optim_kind_name(o->opts.kind),
                      hfc_nn_optim_kind_name(opts->kind));
  HFC_RETURN_ERROR_IF(opts->kind == HFC_NN_SGD && (opts->momentum != 0) != (o->opts.momentum != 0),
                      HFC_EMISMATCH, "optimiser: momentum cannot be switched on or off after creation");
  HFC_FORWARD_IF_ERROR(hfc_nn_optim_opts_check(opts));
  o->opts = *opts;
  return 0;
}

size_t hfc_nn_optim_state_count(const hfc_nn_optim *o) { return o->n_states; }

int hfc_nn_optim_state_at(hfc_nn_optim *o, size_t idx, const char **name, float **data, size_t *n,
                          size_t *param_idx) {
  HFC_RETURN_ERROR_IF(idx >= o->n_states, HFC_ERANGE, "optimiser: state %zu of %zu", idx, o->n_states);
  const state_arr *s = &o->states[idx];
  if (name) *name = s->name;
  if (data) *data = s->data;
  if (n) *n = s->n;
  if (param_idx) *param_idx = s->param_idx;
  return 0;
}

double hfc_nn_lr_at(const hfc_nn_lr_schedule *s, int64_t t) {
  if (t < 0) t = 0;
  double lr = s->base_lr;
  switch (s->kind) {
    case HFC_NN_LR_CONSTANT: break;
    case HFC_NN_LR_STEP:
      if (s->step_size > 0) lr = s->base_lr * pow(s->gamma, (double)(t / s->step_size));
      break;
    case HFC_NN_LR_COSINE:
      if (s->total_steps > 0) {
        double tc = (double)(t < s->total_steps ? t : s->total_steps);
        lr = s->min_lr + (s->base_lr - s->min_lr) * (1.0 + cos(M_PI * tc / (double)s->total_steps)) / 2;
      }
      break;
  }
  if (s->warmup_steps > 0 && t < s->warmup_steps) {
    double f = s->warmup_start_factor;
    lr *= f + (1.0 - f) * (double)t / (double)s->warmup_steps;
  }
  return lr;
}

int hfc_nn_clip_grad_norm(const hfc_nn_optim_param *params, size_t n_params, double max_norm,
                          double *total_norm) {
  double ss = 0;
  for (size_t i = 0; i < n_params; i++) {
    const float *g = params[i].g;
    double s = 0;
    for (size_t k = 0; k < params[i].n; k++) s += (double)g[k] * g[k];
    ss += s;
  }
  double norm = sqrt(ss);
  if (total_norm) *total_norm = norm;
  HFC_RETURN_ERROR_IF(!isfinite(norm), HFC_ERANGE, "gradient norm is not finite");
  double coef = max_norm / (norm + 1e-6);
  if (coef < 1.0) {
    float c = (float)coef;
    for (size_t i = 0; i < n_params; i++)
      for (size_t k = 0; k < params[i].n; k++) params[i].g[k] *= c;
  }
  return 0;
}

void hfc_nn_clip_grad_value(const hfc_nn_optim_param *params, size_t n_params, float clip) {
  for (size_t i = 0; i < n_params; i++)
    for (size_t k = 0; k < params[i].n; k++) {
      float *g = &params[i].g[k];
      if (*g > clip) *g = clip;
      if (*g < -clip) *g = -clip;
    }
}
