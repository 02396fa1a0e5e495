/* The GCN stack; the architecture and its initialisation are in hfc_nn_gcn.h. */
#include "nn/hfc_nn_gcn.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/hfc_alloc.h"
#include "core/hfc_error.h"
#include "nn/hfc_nn_init.h"

#define NAME_LEN 48

typedef struct gcn_conv {
  hfc_nn_graphconv_desc d;
  size_t n_w, n_b;
  float *w, *b, *dw, *db; /* owned */
  float *z;               /* owned: A x of the last forward, [N, c_in] */
} gcn_conv;

struct hfc_nn_gcn {
  const hfc_nn_graph *graph; /* borrowed */
  hfc_nn_gcn_opts opts;
  int n_convs;       /* 2 n_blocks + 2: in, block convs in order, out */
  gcn_conv *convs;   /* owned, [n_convs] */
  float **r;         /* owned, [n_blocks + 1] block inputs/outputs after ELU, each [N, c_hidden] */
  float **e;         /* owned, [n_blocks] ELU(conv1(r_k)), each [N, c_hidden] */
  float *g_r, *g_e;  /* owned backward scratch, [N, c_hidden] each */
  hfc_nn_optim_param *params; /* owned, [2 n_convs] */
  char (*names)[NAME_LEN];    /* owned, [2 n_convs] */
  int have_forward;
};

int hfc_nn_gcn_opts_check(const hfc_nn_gcn_opts *o) {
  HFC_RETURN_ERROR_IF(o->c_in < 1, HFC_EINVAL, "gcn: c_in %d must be >= 1", o->c_in);
  HFC_RETURN_ERROR_IF(o->c_hidden < 1, HFC_EINVAL, "gcn: c_hidden %d must be >= 1", o->c_hidden);
  HFC_RETURN_ERROR_IF(o->c_out < 1, HFC_EINVAL, "gcn: c_out %d must be >= 1", o->c_out);
  HFC_RETURN_ERROR_IF(o->n_blocks < 0 || o->n_blocks > 100000, HFC_EINVAL,
                      "gcn: n_blocks %d out of range", o->n_blocks);
  HFC_RETURN_ERROR_IF(o->per_node != 0 && o->per_node != 1, HFC_EINVAL,
                      "gcn: per_node must be 0 or 1, not %d", o->per_node);
  return 0;
}

void hfc_nn_gcn_free(hfc_nn_gcn *g) {
  if (!g) return;
  if (g->convs)
    for (int i = 0; i < g->n_convs; i++) {
      gcn_conv *c = &g->convs[i];
      free(c->w);
      free(c->b);
      free(c->dw);
      free(c->db);
      free(c->z);
    }
  if (g->r)
    for (int k = 0; k <= g->opts.n_blocks; k++) free(g->r[k]);
  if (g->e)
    for (int k = 0; k < g->opts.n_blocks; k++) free(g->e[k]);
  free(g->convs);
  free(g->r);
  free(g->e);
  free(g->g_r);
  free(g->g_e);
  free(g->params);
  free(g->names);
  free(g);
}

/* Index of a conv's name prefix: "in", "blockK.conv1", "blockK.conv2", "out". */
static void conv_prefix(const hfc_nn_gcn *g, int i, char *buf, size_t len) {
  if (i == 0)
    snprintf(buf, len, "in");
  else if (i == g->n_convs - 1)
    snprintf(buf, len, "out");
  else
    snprintf(buf, len, "block%d.conv%d", (i - 1) / 2, (i - 1) % 2 + 1);
}

static float *new_floats(size_t n) { return hfc_calloc_array(n, sizeof(float)); }

static int conv_init(hfc_nn_gcn *g, int i) {
  gcn_conv *c = &g->convs[i];
  const hfc_nn_gcn_opts *o = &g->opts;
  size_t N = g->graph->n_nodes;
  c->d.batch = 1;
  c->d.c_in = i == 0 ? o->c_in : o->c_hidden;
  c->d.c_out = i == g->n_convs - 1 ? o->c_out : o->c_hidden;
  c->d.per_node_weights = o->per_node;
  c->d.per_node_bias = o->per_node;
  c->n_w = hfc_nn_graphconv_n_weights(g->graph, &c->d);
  c->n_b = hfc_nn_graphconv_n_bias(g->graph, &c->d);
  c->w = new_floats(c->n_w);
  c->dw = new_floats(c->n_w);
  c->b = new_floats(c->n_b);
  c->db = new_floats(c->n_b);
  c->z = hfc_calloc_array(N, (size_t)c->d.c_in * sizeof(float));
  if (!c->w || !c->dw || !c->b || !c->db || !c->z) return HFC_ENOMEM;

  char prefix[NAME_LEN - 8];
  conv_prefix(g, i, prefix, sizeof prefix);
  char *wname = g->names[2 * i], *bname = g->names[2 * i + 1];
  snprintf(wname, NAME_LEN, "%s.weight", prefix);
  snprintf(bname, NAME_LEN, "%s.bias", prefix);

  /* Convs followed by an ELU get He's bound (ELU is ReLU-like for s > 0); the ones feeding a
   * residual sum or the output get Xavier's, which keeps the residual branch smaller. */
  int he = i == 0 || (i < g->n_convs - 1 && (i - 1) % 2 == 0);
  double ci = c->d.c_in, co = c->d.c_out;
  double bound = he ? hfc_nn_gain(HFC_NN_GAIN_RELU, 0) * sqrt(3.0 / ci) : sqrt(6.0 / (ci + co));
  hfc_nn_fill_uniform(c->w, c->n_w, -bound, bound, o->seed, hfc_nn_stream_of(wname));

  hfc_nn_optim_param *pw = &g->params[2 * i], *pb = &g->params[2 * i + 1];
  *pw = hfc_nn_optim_param_make(wname, c->w, c->dw, c->n_w);
  *pb = hfc_nn_optim_param_make(bname, c->b, c->db, c->n_b);
  if (o->per_node) {
    pw->n_dims = 3;
    pw->shape[0] = (int64_t)N;
    pw->shape[1] = c->d.c_in;
    pw->shape[2] = c->d.c_out;
    pb->n_dims = 2;
    pb->shape[0] = (int64_t)N;
    pb->shape[1] = c->d.c_out;
  } else {
    pw->n_dims = 2;
    pw->shape[0] = c->d.c_in;
    pw->shape[1] = c->d.c_out;
    pb->n_dims = 1;
    pb->shape[0] = c->d.c_out;
  }
  return 0;
}

int hfc_nn_gcn_create(const hfc_nn_graph *graph, const hfc_nn_gcn_opts *opts, hfc_nn_gcn **out) {
  int rc = 0;
  *out = NULL;
  HFC_RETURN_ERROR_IF(!graph || graph->n_nodes == 0, HFC_EINVAL, "gcn: empty graph");
  HFC_FORWARD_IF_ERROR(hfc_nn_gcn_opts_check(opts));
  hfc_nn_gcn *g;
  HFC_NEW_ZEROED(g, 1);
  if (!g) return HFC_ENOMEM;
  g->graph = graph;
  g->opts = *opts;
  g->n_convs = 2 * opts->n_blocks + 2;
  size_t N = graph->n_nodes, nb = (size_t)opts->n_blocks;
  HFC_NEW_ZEROED(g->convs, (size_t)g->n_convs);
  HFC_NEW_ZEROED(g->r, nb + 1);
  HFC_NEW_ZEROED(g->e, nb);
  HFC_NEW_ZEROED(g->params, 2 * (size_t)g->n_convs);
  HFC_NEW_ZEROED(g->names, 2 * (size_t)g->n_convs);
  g->g_r = hfc_calloc_array(N, (size_t)opts->c_hidden * sizeof(float));
  g->g_e = hfc_calloc_array(N, (size_t)opts->c_hidden * sizeof(float));
  if (!g->convs || !g->r || !g->e || !g->params || !g->names || !g->g_r || !g->g_e) {
    rc = HFC_ENOMEM;
    goto out_;
  }
  for (size_t k = 0; k <= nb; k++)
    if (!(g->r[k] = hfc_calloc_array(N, (size_t)opts->c_hidden * sizeof(float)))) {
      rc = HFC_ENOMEM;
      goto out_;
    }
  for (size_t k = 0; k < nb; k++)
    if (!(g->e[k] = hfc_calloc_array(N, (size_t)opts->c_hidden * sizeof(float)))) {
      rc = HFC_ENOMEM;
      goto out_;
    }
  for (int i = 0; i < g->n_convs; i++) HFC_CHECK_GOTO(rc, conv_init(g, i), out_);
  *out = g;
  return 0;
out_:
  hfc_nn_gcn_free(g);
  return rc;
}

static void elu_inplace(float *restrict s, size_t n) {
  for (size_t i = 0; i < n; i++) s[i] = s[i] > 0 ? s[i] : expm1f(s[i]);
}

/* g *= ELU'(s) written through the ELU's output o: 1 for o > 0, exp(s) = o + 1 otherwise. */
static void elu_backward(float *restrict g, const float *restrict o, size_t n) {
  for (size_t i = 0; i < n; i++) g[i] *= o[i] > 0 ? 1.0f : o[i] + 1.0f;
}

static int conv_forward(const hfc_nn_gcn *g, int i, const float *x, float *y) {
  gcn_conv *c = &g->convs[i];
  return hfc_nn_graphconv_forward(g->graph, &c->d, x, c->w, c->b, c->z, y);
}

static int conv_backward(const hfc_nn_gcn *g, int i, const float *dy, float *dx) {
  gcn_conv *c = &g->convs[i];
  return hfc_nn_graphconv_backward(g->graph, &c->d, c->z, c->w, dy, dx, c->dw, c->db);
}

int hfc_nn_gcn_forward(hfc_nn_gcn *g, const float *x, float *y) {
  size_t nh = g->graph->n_nodes * (size_t)g->opts.c_hidden;
  int nb = g->opts.n_blocks;
  g->have_forward = 0;
  HFC_FORWARD_IF_ERROR(conv_forward(g, 0, x, g->r[0]));
  elu_inplace(g->r[0], nh);
  for (int k = 0; k < nb; k++) {
    HFC_FORWARD_IF_ERROR(conv_forward(g, 1 + 2 * k, g->r[k], g->e[k]));
    elu_inplace(g->e[k], nh);
    float *restrict s = g->r[k + 1];
    HFC_FORWARD_IF_ERROR(conv_forward(g, 2 + 2 * k, g->e[k], s));
    const float *restrict rk = g->r[k];
    for (size_t j = 0; j < nh; j++) s[j] += rk[j];
    elu_inplace(s, nh);
  }
  HFC_FORWARD_IF_ERROR(conv_forward(g, g->n_convs - 1, g->r[nb], y));
  g->have_forward = 1;
  return 0;
}

int hfc_nn_gcn_backward(hfc_nn_gcn *g, const float *dy, float *dx) {
  HFC_RETURN_ERROR_IF(!g->have_forward, HFC_EINVAL, "gcn: backward without a forward pass");
  size_t N = g->graph->n_nodes, nh = N * (size_t)g->opts.c_hidden;
  int nb = g->opts.n_blocks;
  /* g_r holds dL/dr_k as k walks down; the residual branch's conv1 backward accumulates into the
   * identity path's share already there. */
  memset(g->g_r, 0, nh * sizeof(float));
  HFC_FORWARD_IF_ERROR(conv_backward(g, g->n_convs - 1, dy, g->g_r));
  for (int k = nb - 1; k >= 0; k--) {
    elu_backward(g->g_r, g->r[k + 1], nh);
    memset(g->g_e, 0, nh * sizeof(float));
    HFC_FORWARD_IF_ERROR(conv_backward(g, 2 + 2 * k, g->g_r, g->g_e));
    elu_backward(g->g_e, g->e[k], nh);
    HFC_FORWARD_IF_ERROR(conv_backward(g, 1 + 2 * k, g->g_e, g->g_r));
  }
  elu_backward(g->g_r, g->r[0], nh);
  if (dx) memset(dx, 0, N * (size_t)g->opts.c_in * sizeof(float));
  HFC_FORWARD_IF_ERROR(conv_backward(g, 0, g->g_r, dx));
  return 0;
}

void hfc_nn_gcn_zero_grad(hfc_nn_gcn *g) {
  for (int i = 0; i < g->n_convs; i++) {
    memset(g->convs[i].dw, 0, g->convs[i].n_w * sizeof(float));
    memset(g->convs[i].db, 0, g->convs[i].n_b * sizeof(float));
  }
}

const hfc_nn_optim_param *hfc_nn_gcn_params(hfc_nn_gcn *g, size_t *n_params) {
  *n_params = 2 * (size_t)g->n_convs;
  return g->params;
}

size_t hfc_nn_gcn_n_weights(const hfc_nn_gcn *g) {
  size_t n = 0;
  for (int i = 0; i < g->n_convs; i++) n += g->convs[i].n_w + g->convs[i].n_b;
  return n;
}

const hfc_nn_gcn_opts *hfc_nn_gcn_get_opts(const hfc_nn_gcn *g) { return &g->opts; }
const hfc_nn_graph *hfc_nn_gcn_get_graph(const hfc_nn_gcn *g) { return g->graph; }
