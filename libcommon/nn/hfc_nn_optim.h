/* Optimisers (SGD, Adam, AdamW, Adamax), learning-rate schedules and gradient clipping over a
 * plain list of parameter arrays, with PyTorch 1.13's update rules (torch/optim/sgd.py, adam.py, adamw.py, adamax.py;
 * single-tensor path, maximize=False, amsgrad=False, foreach=False). For parameter p, gradient g,
 * step t (1 for the first update), learning rate lr (already times the group's lr_mult) and
 * weight decay wd (0 for groups with weight_decay == 0):
 *
 *   SGD:    d = g + wd p;  if momentum != 0:  b = d at t == 1, else b = momentum b + (1 - dampening) d;
 *           d = nesterov ? d + momentum b : b;   p -= lr d
 *   Adam:   d = g + wd p;  m = beta1 m + (1 - beta1) d;  v = beta2 v + (1 - beta2) d^2
 *           p -= (lr / (1 - beta1^t)) * m / (sqrt(v) / sqrt(1 - beta2^t) + eps)
 *   AdamW:  p *= 1 - lr wd;  then Adam with d = g
 *   Adamax: d = g + wd p;  m = beta1 m + (1 - beta1) d;  u = max(beta2 u, |d| + eps)
 *           p -= (lr / (1 - beta1^t)) * m / u
 *
 * Arithmetic per element is float32 as in PyTorch, in ATen's operation order (mul_ then
 * add_(x, alpha) = self + alpha x; addcmul_ = self + value * t1 * t2 and addcdiv_ =
 * self + value * t1 / t2, left to right); the bias corrections, step sizes and AdamW's
 * 1 - lr wd are computed in double and rounded once, as PyTorch's Python scalars are. Updates are
 * element-wise, so results do not depend on the thread count. */
#ifndef HFC_NN_OPTIM_H
#define HFC_NN_OPTIM_H

#include <stddef.h>
#include <stdint.h>

#define HFC_NN_OPTIM_MAX_DIMS 8

/* One parameter tensor, all borrowed: p (updated in place) and g hold n floats, valid for the
 * optimiser's lifetime. name (PyTorch-style, "layer1.0.conv1.weight") names the state arrays and
 * checkpoint tensors. shape is only for files (n_dims == 0: saved as [n]). lr_mult scales the
 * learning rate of this tensor; weight_decay == 0 exempts it from decay (biases, norms). */
typedef struct hfc_nn_optim_param {
  const char *name;
  float *p;
  float *g;
  size_t n;
  int n_dims;
  int64_t shape[HFC_NN_OPTIM_MAX_DIMS];
  float lr_mult;
  int weight_decay;
} hfc_nn_optim_param;

/* A tensor with lr_mult 1 and decay on; shape [n]. */
hfc_nn_optim_param hfc_nn_optim_param_make(const char *name, float *p, float *g, size_t n);

typedef struct hfc_nn_net hfc_nn_net; /* nn/hfc_nn_net.h */
/* The trainable parameters of a network (every hfc_nn_param with value and grad; buffers such as
 * running statistics are skipped), in the net's order, with their shapes, lr_mult 1 and
 * weight_decay 1. Names and arrays are borrowed from the net: valid while it lives and no layer
 * is added. *out (caller frees with free()) holds *n entries. */
int hfc_nn_optim_params_from_net(hfc_nn_net *net, hfc_nn_optim_param **out, size_t *n);

typedef enum hfc_nn_optim_kind {
  HFC_NN_SGD,
  HFC_NN_ADAM,
  HFC_NN_ADAMW,
  HFC_NN_ADAMAX
} hfc_nn_optim_kind;

typedef struct hfc_nn_optim_opts {
  hfc_nn_optim_kind kind;
  double lr;           /* base learning rate (the schedule's, when one is used) */
  double weight_decay; /* L2 (SGD, Adam, Adamax) or decoupled (AdamW) */
  double momentum;     /* SGD */
  double dampening;    /* SGD */
  int nesterov;        /* SGD: needs momentum > 0 and dampening == 0, as PyTorch */
  double beta1, beta2; /* Adam, AdamW, Adamax */
  double eps;
} hfc_nn_optim_opts;

/* PyTorch's defaults: SGD lr 1e-3 (PyTorch has none) momentum 0; Adam lr 1e-3 betas
 * (0.9, 0.999) eps 1e-8 wd 0; AdamW the same with wd 1e-2; Adamax lr 2e-3. */
hfc_nn_optim_opts hfc_nn_optim_defaults(hfc_nn_optim_kind kind);
/* "sgd", "adam", "adamw", "adamax"; and back (-1 when unknown). */
const char *hfc_nn_optim_kind_name(hfc_nn_optim_kind kind);
int hfc_nn_optim_kind_parse(const char *s);
/* Ranges (lr >= 0, 0 <= betas < 1, eps >= 0, ...); HFC_EINVAL naming the field. */
int hfc_nn_optim_opts_check(const hfc_nn_optim_opts *o);

typedef struct hfc_nn_optim hfc_nn_optim;

/* Copies opts and the parameter list (the arrays stay borrowed) and allocates zeroed state.
 * Names must be unique. *out is owned by the caller: hfc_nn_optim_free. */
int hfc_nn_optim_create(const hfc_nn_optim_opts *opts, const hfc_nn_optim_param *params, size_t n_params,
                        hfc_nn_optim **out);
void hfc_nn_optim_free(hfc_nn_optim *o); /* NULL is a no-op */

/* One update of every parameter with learning rate lr (from hfc_nn_lr_at, or opts.lr), then
 * step += 1. Gradients are read, never changed. */
int hfc_nn_optim_step(hfc_nn_optim *o, double lr);
/* Updates done so far (PyTorch's state "step"). */
int64_t hfc_nn_optim_step_count(const hfc_nn_optim *o);
void hfc_nn_optim_set_step_count(hfc_nn_optim *o, int64_t step);
/* Borrowed. */
const hfc_nn_optim_opts *hfc_nn_optim_get_opts(const hfc_nn_optim *o);
/* The optimiser's copy of its parameter list (borrowed, *n entries). */
const hfc_nn_optim_param *hfc_nn_optim_get_params(const hfc_nn_optim *o, size_t *n);
/* Replaces the hyper-parameters (same kind required, HFC_EMISMATCH otherwise). */
int hfc_nn_optim_set_opts(hfc_nn_optim *o, const hfc_nn_optim_opts *opts);

/* State arrays for checkpoints, named "<param>.<buffer>" with PyTorch's buffer names:
 * SGD "momentum_buffer" (only with momentum != 0), Adam/AdamW "exp_avg" and "exp_avg_sq",
 * Adamax "exp_avg" and "exp_inf". Each has the size of its parameter. */
size_t hfc_nn_optim_state_count(const hfc_nn_optim *o);
/* Borrowed name and writable data (write to import state) of state array idx; param_idx gets the
 * index of its parameter. HFC_ERANGE when idx >= count. */
int hfc_nn_optim_state_at(hfc_nn_optim *o, size_t idx, const char **name, float **data, size_t *n,
                          size_t *param_idx);

/* ---------------------------------------------------------------- schedules */

typedef enum hfc_nn_lr_kind {
  HFC_NN_LR_CONSTANT, /* base_lr */
  HFC_NN_LR_STEP,     /* base_lr * gamma^floor(t / step_size)                 (StepLR) */
  HFC_NN_LR_COSINE    /* min_lr + (base_lr - min_lr) (1 + cos(pi min(t, T) / T)) / 2,
                         T = total_steps                            (CosineAnnealingLR, closed form) */
} hfc_nn_lr_kind;

/* t counts updates done (0 for the first). With warmup_steps W > 0 the rate above is multiplied
 * by f + (1 - f) t / W for t < W, f = warmup_start_factor (LinearLR's start_factor). */
typedef struct hfc_nn_lr_schedule {
  hfc_nn_lr_kind kind;
  double base_lr;
  int64_t step_size; /* STEP */
  double gamma;      /* STEP */
  int64_t total_steps; /* COSINE */
  double min_lr;       /* COSINE */
  int64_t warmup_steps;
  double warmup_start_factor;
} hfc_nn_lr_schedule;

/* Learning rate for update number t (0-based). */
double hfc_nn_lr_at(const hfc_nn_lr_schedule *s, int64_t t);

/* ---------------------------------------------------------------- clipping */

/* torch.nn.utils.clip_grad_norm_ (norm_type 2): total = sqrt(sum of all g^2) (accumulated in
 * double, in parameter order), then every g *= min(1, max_norm / (total + 1e-6)). *total_norm
 * (may be NULL) gets the norm before clipping. Non-finite norm: HFC_ERANGE, gradients untouched. */
int hfc_nn_clip_grad_norm(const hfc_nn_optim_param *params, size_t n_params, double max_norm,
                          double *total_norm);
/* torch.nn.utils.clip_grad_value_: every g clamped to [-clip, clip]. */
void hfc_nn_clip_grad_value(const hfc_nn_optim_param *params, size_t n_params, float clip);

#endif
