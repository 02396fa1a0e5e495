/* Checkpoints; the layout is in hfc_nn_ckpt.h. */
#include "nn/hfc_nn_ckpt.h"

#include <errno.h>
#include <inttypes.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/hfc_alloc.h"
#include "core/hfc_error.h"
#include "nn/hfc_nn_net.h"

#define N_HYPER 8
#define STATE_PREFIX "optimizer."

static void param_shape(const hfc_nn_optim_param *p, hfc_st_entry *e) {
  if (p->n_dims > 0) {
    e->n_dims = p->n_dims;
    memcpy(e->shape, p->shape, sizeof(int64_t) * (size_t)p->n_dims);
  } else {
    e->n_dims = 1;
    e->shape[0] = (int64_t)p->n;
  }
}

static double *hyper_slot(hfc_nn_optim_opts *o, int i) {
  double *s[N_HYPER - 1] = {&o->lr, &o->weight_decay, &o->momentum, &o->dampening,
                            &o->beta1, &o->beta2, &o->eps};
  return i < N_HYPER - 1 ? s[i] : NULL;
}
static const char *const k_hyper_keys[N_HYPER] = {"hfc.lr",        "hfc.weight_decay", "hfc.momentum",
                                                  "hfc.dampening", "hfc.beta1",        "hfc.beta2",
                                                  "hfc.eps",       "hfc.nesterov"};

static int save_core(const char *path, const hfc_nn_optim_param *params, size_t n_params,
                     const hfc_st_entry *more, size_t n_more, const hfc_nn_optim *opt,
                     const hfc_st_meta *extra, size_t n_extra) {
  int rc = 0;
  hfc_nn_optim *o = (hfc_nn_optim *)opt; /* state_at hands out writable pointers; we only read */
  size_t n_states = o ? hfc_nn_optim_state_count(o) : 0;
  hfc_st_entry *e = NULL;
  hfc_st_meta *m = NULL;
  char **names = NULL;
  char vals[N_HYPER + 2][40];
  for (size_t i = 0; i < n_extra; i++)
    HFC_RETURN_ERROR_IF(!extra[i].key || strncmp(extra[i].key, "hfc.", 4) == 0 ||
                            strcmp(extra[i].key, "format") == 0,
                        HFC_EINVAL, "%s: metadata key \"%s\" is reserved", path,
                        extra[i].key ? extra[i].key : "(null)");
  size_t n_opt_params = 0;
  const hfc_nn_optim_param *oparams = o ? hfc_nn_optim_get_params(o, &n_opt_params) : NULL;
  HFC_NEW_ZEROED(e, n_params + n_states + n_more);
  HFC_NEW_ZEROED(names, n_states);
  HFC_NEW_ZEROED(m, n_extra + N_HYPER + 4);
  if (!e || !names || !m) HFC_FAIL_GOTO(rc, out_, HFC_ENOMEM, "%s: out of memory", path);
  for (size_t i = 0; i < n_params; i++) {
    e[i].name = params[i].name;
    e[i].dtype = HFC_ST_F32;
    param_shape(&params[i], &e[i]);
    e[i].data = params[i].p;
    if (hfc_safetensors_numel(e[i].shape, e[i].n_dims) != (int64_t)params[i].n)
      HFC_FAIL_GOTO(rc, out_, HFC_EMISMATCH, "%s: parameter \"%s\": shape does not hold %zu values",
                    path, params[i].name, params[i].n);
  }
  for (size_t s = 0; s < n_states; s++) {
    const char *sn;
    float *data;
    size_t pi;
    hfc_nn_optim_state_at(o, s, &sn, &data, NULL, &pi);
    size_t len = strlen(STATE_PREFIX) + strlen(sn) + 1;
    names[s] = hfc_malloc_array(len, 1);
    if (!names[s]) HFC_FAIL_GOTO(rc, out_, HFC_ENOMEM, "%s: out of memory", path);
    snprintf(names[s], len, STATE_PREFIX "%s", sn);
    hfc_st_entry *t = &e[n_params + s];
    t->name = names[s];
    t->dtype = HFC_ST_F32;
    param_shape(&oparams[pi], t);
    t->data = data;
  }
  for (size_t i = 0; i < n_more; i++) e[n_params + n_states + i] = more[i];
  size_t nm = 0;
  m[nm++] = (hfc_st_meta){"format", "pt"};
  m[nm++] = (hfc_st_meta){"hfc.checkpoint", "1"};
  snprintf(vals[0], sizeof vals[0], "%" PRId64, o ? hfc_nn_optim_step_count(o) : 0);
  m[nm++] = (hfc_st_meta){"hfc.step", vals[0]};
  if (o) {
    hfc_nn_optim_opts op = *hfc_nn_optim_get_opts(o);
    m[nm++] = (hfc_st_meta){"hfc.optimizer", hfc_nn_optim_kind_name(op.kind)};
    for (int i = 0; i < N_HYPER; i++) {
      if (i < N_HYPER - 1)
        snprintf(vals[i + 1], sizeof vals[i + 1], "%.17g", *hyper_slot(&op, i));
      else
        snprintf(vals[i + 1], sizeof vals[i + 1], "%d", op.nesterov ? 1 : 0);
      m[nm++] = (hfc_st_meta){k_hyper_keys[i], vals[i + 1]};
    }
  }
  for (size_t i = 0; i < n_extra; i++) m[nm++] = extra[i];
  rc = hfc_safetensors_write(path, e, n_params + n_states + n_more, m, nm);
out_:
  if (names)
    for (size_t s = 0; s < n_states; s++) free(names[s]);
  free(names);
  free(e);
  free(m);
  return rc;
}

int hfc_nn_ckpt_save(const char *path, const hfc_nn_optim_param *params, size_t n_params,
                     const hfc_nn_optim *opt, const hfc_st_meta *extra, size_t n_extra) {
  return save_core(path, params, n_params, NULL, 0, opt, extra, n_extra);
}

static int meta_double(const hfc_safetensors_file *f, const char *path, const char *key, double *v) {
  const char *s = hfc_safetensors_meta_get(f, key);
  HFC_RETURN_ERROR_IF(!s, HFC_EFORMAT, "%s: checkpoint metadata has no \"%s\"", path, key);
  char *end;
  errno = 0;
  *v = strtod(s, &end);
  HFC_RETURN_ERROR_IF(end == s || *end || errno == ERANGE, HFC_EFORMAT,
                      "%s: checkpoint metadata \"%s\" = \"%.40s\" is not a number", path, key, s);
  return 0;
}

/* The entry for a tensor of the param's shape, or an error naming path. */
static int expect_tensor(const hfc_safetensors_file *f, const char *path, const char *name,
                         const hfc_nn_optim_param *p, const hfc_st_entry **out) {
  const hfc_st_entry *t = hfc_safetensors_find(f, name);
  HFC_RETURN_ERROR_IF(!t, HFC_EFORMAT, "%s: checkpoint has no tensor \"%s\"", path, name);
  HFC_RETURN_ERROR_IF(t->dtype != HFC_ST_F32, HFC_EFORMAT, "%s: tensor \"%s\" is %s, not F32", path,
                      name, hfc_safetensors_dtype_name(t->dtype));
  hfc_st_entry want = {0};
  param_shape(p, &want);
  int same = want.n_dims == t->n_dims;
  for (int d = 0; same && d < want.n_dims; d++) same = want.shape[d] == t->shape[d];
  HFC_RETURN_ERROR_IF(!same, HFC_EMISMATCH, "%s: tensor \"%s\" does not have the model's shape",
                      path, name);
  *out = t;
  return 0;
}

/* Checks everything, then copies; f stays the caller's. */
static int load_core(const hfc_safetensors_file *f, const char *path, const hfc_nn_optim_param *params,
                     size_t n_params, hfc_nn_optim *opt) {
  int rc = 0;
  const hfc_st_entry **src = NULL;
  char name[1024];
  size_t n_states = opt ? hfc_nn_optim_state_count(opt) : 0;
  hfc_nn_optim_opts op;
  int64_t step = 0;
  size_t n_opt_params = 0;
  const hfc_nn_optim_param *oparams = opt ? hfc_nn_optim_get_params(opt, &n_opt_params) : NULL;
  HFC_NEW_ARRAY(src, n_params + n_states);
  if (!src) HFC_FAIL_GOTO(rc, out_, HFC_ENOMEM, "%s: out of memory", path);
  for (size_t i = 0; i < n_params; i++)
    HFC_CHECK_GOTO(rc, expect_tensor(f, path, params[i].name, &params[i], &src[i]), out_);
  if (opt) {
    op = *hfc_nn_optim_get_opts(opt);
    const char *kind = hfc_safetensors_meta_get(f, "hfc.optimizer");
    if (!kind) HFC_FAIL_GOTO(rc, out_, HFC_EFORMAT, "%s: checkpoint holds no optimiser state", path);
    if (hfc_nn_optim_kind_parse(kind) != (int)op.kind)
      HFC_FAIL_GOTO(rc, out_, HFC_EMISMATCH, "%s: checkpoint optimiser is \"%.20s\", not \"%s\"",
                    path, kind, hfc_nn_optim_kind_name(op.kind));
    for (int i = 0; i < N_HYPER - 1; i++)
      HFC_CHECK_GOTO(rc, meta_double(f, path, k_hyper_keys[i], hyper_slot(&op, i)), out_);
    double nest, st;
    HFC_CHECK_GOTO(rc, meta_double(f, path, "hfc.nesterov", &nest), out_);
    HFC_CHECK_GOTO(rc, meta_double(f, path, "hfc.step", &st), out_);
    op.nesterov = nest != 0;
    if (!(st >= 0 && st < 9e15) || st != (double)(int64_t)st)
      HFC_FAIL_GOTO(rc, out_, HFC_EFORMAT, "%s: checkpoint step is not a count", path);
    step = (int64_t)st;
    for (size_t s = 0; s < n_states; s++) {
      const char *sn;
      size_t pi;
      hfc_nn_optim_state_at(opt, s, &sn, NULL, NULL, &pi);
      snprintf(name, sizeof name, STATE_PREFIX "%s", sn);
      HFC_CHECK_GOTO(rc, expect_tensor(f, path, name, &oparams[pi], &src[n_params + s]), out_);
    }
    HFC_CHECK_GOTO(rc, hfc_nn_optim_set_opts(opt, &op), out_);
  }
  for (size_t i = 0; i < n_params; i++) memcpy(params[i].p, src[i]->data, params[i].n * sizeof(float));
  for (size_t s = 0; s < n_states; s++) {
    float *data;
    size_t n;
    hfc_nn_optim_state_at(opt, s, NULL, &data, &n, NULL);
    memcpy(data, src[n_params + s]->data, n * sizeof(float));
  }
  if (opt) hfc_nn_optim_set_step_count(opt, step);
out_:
  free(src);
  return rc;
}

int hfc_nn_ckpt_load(const char *path, const hfc_nn_optim_param *params, size_t n_params,
                     hfc_nn_optim *opt, hfc_safetensors_file **file_out) {
  hfc_safetensors_file *f;
  if (file_out) *file_out = NULL;
  HFC_FORWARD_IF_ERROR(hfc_safetensors_read(path, &f));
  int rc = load_core(f, path, params, n_params, opt);
  if (rc == 0 && file_out)
    *file_out = f;
  else
    hfc_safetensors_free(f);
  return rc;
}

/* The net's buffers (parameters without a gradient) as entries. */
static int net_buffers(hfc_nn_net *net, hfc_st_entry **out, size_t *n) {
  int total = hfc_nn_net_n_params(net);
  hfc_st_entry *e = NULL;
  *out = NULL;
  *n = 0;
  HFC_NEW_ZEROED(e, (size_t)(total > 0 ? total : 1));
  if (!e) return HFC_ENOMEM;
  size_t k = 0;
  for (int i = 0; i < total; i++) {
    hfc_nn_param *p = hfc_nn_net_param(net, i);
    if (p->value && p->grad) continue; /* trainable: saved through the parameter list */
    e[k].name = p->name;
    e[k].dtype = p->value_i64 ? HFC_ST_I64 : HFC_ST_F32;
    e[k].data = p->value_i64 ? (const void *)p->value_i64 : (const void *)p->value;
    e[k].n_dims = p->ndim;
    for (int d = 0; d < p->ndim; d++) e[k].shape[d] = p->shape[d];
    if (!e[k].data) continue;
    k++;
  }
  *out = e;
  *n = k;
  return 0;
}

int hfc_nn_ckpt_save_net(const char *path, hfc_nn_net *net, const hfc_nn_optim *opt,
                         const hfc_st_meta *extra, size_t n_extra) {
  hfc_nn_optim_param *params = NULL;
  hfc_st_entry *bufs = NULL;
  size_t n_params, n_bufs;
  int rc;
  HFC_CHECK_GOTO(rc, hfc_nn_optim_params_from_net(net, &params, &n_params), out_);
  HFC_CHECK_GOTO(rc, net_buffers(net, &bufs, &n_bufs), out_);
  rc = save_core(path, params, n_params, bufs, n_bufs, opt, extra, n_extra);
out_:
  free(params);
  free(bufs);
  return rc;
}

int hfc_nn_ckpt_load_net(const char *path, hfc_nn_net *net, hfc_nn_optim *opt,
                         hfc_safetensors_file **file_out) {
  hfc_nn_optim_param *params = NULL;
  hfc_st_entry *bufs = NULL;
  hfc_safetensors_file *f = NULL;
  size_t n_params, n_bufs;
  int rc;
  if (file_out) *file_out = NULL;
  HFC_CHECK_GOTO(rc, hfc_nn_optim_params_from_net(net, &params, &n_params), out_);
  HFC_CHECK_GOTO(rc, net_buffers(net, &bufs, &n_bufs), out_);
  HFC_CHECK_GOTO(rc, hfc_safetensors_read(path, &f), out_);
  const hfc_st_entry **src = NULL;
  HFC_NEW_ARRAY(src, n_bufs + 1);
  if (!src) HFC_FAIL_GOTO(rc, out_, HFC_ENOMEM, "%s: out of memory", path);
  for (size_t i = 0; i < n_bufs; i++) {
    const hfc_st_entry *t = hfc_safetensors_find(f, bufs[i].name);
    int same = t && t->dtype == bufs[i].dtype && t->n_dims == bufs[i].n_dims;
    for (int d = 0; same && d < t->n_dims; d++) same = t->shape[d] == bufs[i].shape[d];
    if (!same) {
      free(src);
      HFC_FAIL_GOTO(rc, out_, HFC_EFORMAT, "%s: buffer \"%s\" is missing or has another dtype or shape",
                    path, bufs[i].name);
    }
    src[i] = t;
  }
  rc = load_core(f, path, params, n_params, opt);
  if (rc == 0)
    for (size_t i = 0; i < n_bufs; i++) {
      size_t nb = (size_t)hfc_safetensors_numel(bufs[i].shape, bufs[i].n_dims) *
                  hfc_safetensors_dtype_size(bufs[i].dtype);
      memcpy((void *)bufs[i].data, src[i]->data, nb);
    }
  free(src);
  if (rc == 0 && file_out) {
    *file_out = f;
    f = NULL;
  }
out_:
  hfc_safetensors_free(f);
  free(params);
  free(bufs);
  return rc;
}
