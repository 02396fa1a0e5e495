/* The network container: a list of layers in topological order over named values, one arena for
 * activations, and the config parser.
 *
 * Backward runs the layers in reverse. A value read by several layers gets the sum of their
 * gradients: the first layer (in reverse order) to produce a gradient for it writes the value's
 * gradient buffer directly, later ones write into a scratch buffer that is then added, so the
 * sum is formed in a fixed order without atomics. Layers whose output gradient was never written
 * (not on a path to the output) are skipped. */
#include "nn/hfc_nn_net.h"

#include <ctype.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/hfc_alloc.h"
#include "core/hfc_error.h"
#include "core/hfc_rng.h"
#include "core/hfc_file.h"

#ifdef _OPENMP
#include <omp.h>
#endif

/* Wall clock for profiling (omp_get_wtime where OpenMP is on). */
static double wall_now(void) {
#ifdef _OPENMP
  return omp_get_wtime();
#else
  return 0.0;
#endif
}

typedef struct net_node {
  char name[HFC_NN_NAME_MAX];
  hfc_nn_layer layer;
  int n_in;
  int *in_val;          /* owned: value index of each input (0 = the network input) */
  hfc_nn_tensor *in_t;  /* owned [n_in]: the inputs as views, refreshed each pass */
  hfc_nn_tensor *din_t; /* owned [n_in] */
  hfc_nn_tensor shape1; /* output shape at batch 1 (build time) */
  double fwd_s, bwd_s;  /* accumulated wall time while profiling */
} net_node;

struct hfc_nn_net {
  net_node *nodes;
  int n_nodes, cap_nodes;
  int out_node; /* -1: the last node */
  hfc_nn_tensor in_shape1;
  /* values: index 0 the input, index i + 1 node i's output */
  hfc_nn_tensor *val, *grad; /* owned arrays, data in the arena (val[0].data: the caller's) */
  int *written;
  int n_vals_alloc;
  float **scratch;
  int n_scratch;
  hfc_nn_param *params;
  int n_params, cap_params;
  hfc_nn_arena *arena;
  int ready; /* laid out for setup_shape */
  int setup_shape[HFC_NN_MAX_DIMS];
  int forwarded;
  int want_input_grad;
  int profile;
};

int hfc_nn_net_create(int ndim, const int *sample_shape, hfc_nn_net **out) {
  *out = NULL;
  HFC_RETURN_ERROR_IF(ndim != 1 && ndim != 3, HFC_EINVAL,
                      "network input: %d dimensions per sample (1 or 3 allowed)", ndim);
  int shape[HFC_NN_MAX_DIMS] = {1, 1, 1, 1};
  for (int i = 0; i < ndim; i++) shape[i + 1] = sample_shape[i];
  hfc_nn_net *net = hfc__nn_calloc(1, sizeof *net);
  if (!net) return HFC_ENOMEM;
  net->out_node = -1;
  int rc = hfc_nn_tensor_set_shape(&net->in_shape1, ndim + 1, shape);
  if (rc == 0) rc = hfc_nn_arena_create(0, &net->arena);
  if (rc < 0) {
    hfc_nn_net_free(net);
    return rc;
  }
  *out = net;
  return HFC_OK;
}

void hfc_nn_net_free(hfc_nn_net *net) {
  if (!net) return;
  for (int i = 0; i < net->n_nodes; i++) {
    hfc_nn_layer_free(&net->nodes[i].layer);
    free(net->nodes[i].in_val);
    free(net->nodes[i].in_t);
    free(net->nodes[i].din_t);
  }
  free(net->nodes);
  free(net->val);
  free(net->grad);
  free(net->written);
  free(net->scratch);
  free(net->params);
  hfc_nn_arena_free(net->arena);
  free(net);
}

static int find_value(const hfc_nn_net *net, const char *name) {
  if (strcmp(name, "input") == 0) return 0;
  for (int i = net->n_nodes - 1; i >= 0; i--)
    if (strcmp(net->nodes[i].name, name) == 0) return i + 1;
  return -1;
}

static const hfc_nn_tensor *value_shape1(const hfc_nn_net *net, int v) {
  return v == 0 ? &net->in_shape1 : &net->nodes[v - 1].shape1;
}

static int append_params(hfc_nn_net *net, net_node *nd) {
  if (!nd->layer.ops->params) return HFC_OK;
  int k = nd->layer.ops->params(nd->layer.state, NULL, 0);
  if (net->n_params + k > net->cap_params) {
    int nc = net->cap_params ? net->cap_params : 16;
    while (nc < net->n_params + k) nc *= 2;
    hfc_nn_param *np = hfc_realloc_array(net->params, (size_t)nc, sizeof *np);
    if (!np) return HFC_ENOMEM;
    net->params = np;
    net->cap_params = nc;
  }
  hfc_nn_param *p = net->params + net->n_params;
  nd->layer.ops->params(nd->layer.state, p, k);
  for (int i = 0; i < k; i++) {
    char local[HFC_NN_NAME_MAX];
    snprintf(local, sizeof local, "%s", p[i].name);
    int w = snprintf(p[i].name, sizeof p[i].name, "%s.%s", nd->name, local);
    HFC_RETURN_ERROR_IF(w >= (int)sizeof p[i].name, HFC_EINVAL,
                        "layer '%s': parameter name is longer than %d characters", nd->name,
                        HFC_NN_NAME_MAX - 1);
  }
  net->n_params += k;
  return HFC_OK;
}

int hfc_nn_net_add(hfc_nn_net *net, const char *kind, const char *name, const char *const *inputs,
                   int n_inputs, hfc_nn_opt *opts, int n_opts, const char *where) {
  int rc = HFC_OK;
  const char *wh = where ? where : "network";
  char autoname[HFC_NN_NAME_MAX];
  if (!name || !*name) {
    snprintf(autoname, sizeof autoname, "%s%d", kind, net->n_nodes);
    name = autoname;
  }
  HFC_RETURN_ERROR_IF(strlen(name) >= HFC_NN_NAME_MAX - 24, HFC_EINVAL, "%s: name '%s' is too long",
                      wh, name);
  HFC_RETURN_ERROR_IF(find_value(net, name) >= 0, HFC_EINVAL, "%s: name '%s' is already used", wh,
                      name);
  for (const char *c = name; *c; c++)
    HFC_RETURN_ERROR_IF(!(isalnum((unsigned char)*c) || *c == '_' || *c == '.' || *c == '-'),
                        HFC_EINVAL, "%s: name '%s' has a character other than [A-Za-z0-9_.-]", wh,
                        name);
  if (net->n_nodes == net->cap_nodes) {
    int nc = net->cap_nodes ? 2 * net->cap_nodes : 16;
    net_node *nn = hfc_realloc_array(net->nodes, (size_t)nc, sizeof *nn);
    if (!nn) return HFC_ENOMEM;
    net->nodes = nn;
    net->cap_nodes = nc;
  }
  net_node nd;
  memset(&nd, 0, sizeof nd);
  snprintf(nd.name, sizeof nd.name, "%s", name);
  nd.n_in = n_inputs > 0 ? n_inputs : 1;
  nd.in_val = hfc__nn_malloc((size_t)nd.n_in, sizeof(int));
  nd.in_t = hfc__nn_calloc((size_t)nd.n_in, sizeof(hfc_nn_tensor));
  nd.din_t = hfc__nn_calloc((size_t)nd.n_in, sizeof(hfc_nn_tensor));
  if (!nd.in_val || !nd.in_t || !nd.din_t)
    HFC_FAIL_GOTO(rc, fail, HFC_ENOMEM, "%s: out of memory", wh);
  if (n_inputs > 0) {
    for (int k = 0; k < n_inputs; k++) {
      nd.in_val[k] = find_value(net, inputs[k]);
      if (nd.in_val[k] < 0)
        HFC_FAIL_GOTO(rc, fail, HFC_EINVAL, "%s: input '%s' is not defined above", wh, inputs[k]);
    }
  } else {
    nd.in_val[0] = net->n_nodes; /* previous node's value (or the input when first) */
  }
  for (int k = 0; k < nd.n_in; k++) nd.in_t[k] = *value_shape1(net, nd.in_val[k]);
  hfc_nn_layer_args a = {wh, opts, n_opts, nd.n_in, nd.in_t};
  HFC_CHECK_GOTO(rc, hfc_nn_layer_create(kind, &a, &nd.layer), fail);
  HFC_CHECK_GOTO(rc, nd.layer.ops->setup(nd.layer.state, nd.n_in, nd.in_t, &nd.shape1, NULL), fail);
  net->nodes[net->n_nodes] = nd;
  net->n_nodes++;
  net->ready = 0;
  rc = append_params(net, &net->nodes[net->n_nodes - 1]);
  return rc; /* on failure the node stays and is freed with the net */
fail:
  if (rc != HFC_ENOMEM && strncmp(hfc_error_message(), wh, strlen(wh)) != 0) {
    char msg[512];
    snprintf(msg, sizeof msg, "%s", hfc_error_message());
    hfc_error_set(rc, "%s: %s", wh, msg);
  }
  hfc_nn_layer_free(&nd.layer);
  free(nd.in_val);
  free(nd.in_t);
  free(nd.din_t);
  return rc;
}

int hfc_nn_net_set_output(hfc_nn_net *net, const char *name) {
  int v = find_value(net, name);
  HFC_RETURN_ERROR_IF(v <= 0, HFC_EINVAL, "output '%s' is not a layer of the network", name);
  net->out_node = v - 1;
  return HFC_OK;
}

static int out_node(const hfc_nn_net *net) {
  return net->out_node >= 0 ? net->out_node : net->n_nodes - 1;
}

int hfc_nn_net_n_params(const hfc_nn_net *net) { return net->n_params; }
hfc_nn_param *hfc_nn_net_param(hfc_nn_net *net, int i) {
  return i >= 0 && i < net->n_params ? &net->params[i] : NULL;
}
hfc_nn_param *hfc_nn_net_find_param(hfc_nn_net *net, const char *name) {
  for (int i = 0; i < net->n_params; i++)
    if (strcmp(net->params[i].name, name) == 0) return &net->params[i];
  return NULL;
}
const hfc_nn_tensor *hfc_nn_net_output_shape(const hfc_nn_net *net) {
  return net->n_nodes ? &net->nodes[out_node(net)].shape1 : &net->in_shape1;
}
int hfc_nn_net_n_layers(const hfc_nn_net *net) { return net->n_nodes; }
const hfc_nn_arena *hfc_nn_net_arena(const hfc_nn_net *net) { return net->arena; }

void hfc_nn_net_set_profile(hfc_nn_net *net, int on) {
  net->profile = !!on;
  for (int i = 0; i < net->n_nodes; i++) net->nodes[i].fwd_s = net->nodes[i].bwd_s = 0.0;
}

int hfc_nn_net_layer_info(const hfc_nn_net *net, int i, const char **name, const char **kind,
                          double *fwd_s, double *bwd_s) {
  HFC_RETURN_ERROR_IF(i < 0 || i >= net->n_nodes, HFC_ERANGE, "layer index %d out of range", i);
  const net_node *nd = &net->nodes[i];
  if (name) *name = nd->name;
  if (kind) *kind = nd->layer.ops->kind;
  if (fwd_s) *fwd_s = nd->fwd_s;
  if (bwd_s) *bwd_s = nd->bwd_s;
  return HFC_OK;
}

void hfc_nn_net_set_input_grad(hfc_nn_net *net, int on) {
  if (!!on != net->want_input_grad) net->ready = 0;
  net->want_input_grad = !!on;
}
const hfc_nn_tensor *hfc_nn_net_input_grad(const hfc_nn_net *net) {
  return net->want_input_grad && net->ready ? &net->grad[0] : NULL;
}

const hfc_nn_tensor *hfc_nn_net_value(const hfc_nn_net *net, const char *name) {
  int v = find_value(net, name);
  if (v < 0 || !net->forwarded) return NULL;
  return &net->val[v];
}

void hfc_nn_net_zero_grad(hfc_nn_net *net) {
  for (int i = 0; i < net->n_params; i++)
    if (net->params[i].grad) memset(net->params[i].grad, 0, sizeof(float) * net->params[i].numel);
}

#define splitmix64 hfc_rng_splitmix64

void hfc_nn_net_init_default(hfc_nn_net *net, uint64_t seed) {
  uint64_t s = seed;
  for (int i = 0; i < net->n_params; i++) {
    hfc_nn_param *p = &net->params[i];
    if (!p->trainable || p->fan_in <= 0) continue;
    double bound = 1.0 / sqrt((double)p->fan_in);
    for (size_t k = 0; k < p->numel; k++) {
      double u = (double)(splitmix64(&s) >> 11) * (1.0 / 9007199254740992.0);
      p->value[k] = (float)((2.0 * u - 1.0) * bound);
    }
  }
}

/* Lays out every activation, gradient and workspace for input shape x in the arena. */
static int net_setup(hfc_nn_net *net, const hfc_nn_tensor *x) {
  int nv = net->n_nodes + 1;
  net->ready = 0;
  if (net->n_vals_alloc < nv) {
    free(net->val);
    free(net->grad);
    free(net->written);
    net->n_vals_alloc = 0;
    net->val = hfc__nn_calloc((size_t)nv, sizeof *net->val);
    net->grad = hfc__nn_calloc((size_t)nv, sizeof *net->grad);
    net->written = hfc__nn_calloc((size_t)nv, sizeof *net->written);
    if (!net->val || !net->grad || !net->written) return HFC_ENOMEM;
    net->n_vals_alloc = nv;
  }
  HFC_FORWARD_IF_ERROR(hfc_nn_arena_reset(net->arena));
  net->val[0] = *x;
  net->val[0].owned = 0;
  net->grad[0] = *x;
  net->grad[0].owned = 0;
  net->grad[0].data = NULL;
  if (net->want_input_grad) {
    net->grad[0].data = hfc_nn_arena_floats(net->arena, x->numel);
    if (!net->grad[0].data) return HFC_ENOMEM;
  }
  size_t max_numel = 0;
  int max_in = 0;
  for (int i = 0; i < net->n_nodes; i++) {
    net_node *nd = &net->nodes[i];
    for (int k = 0; k < nd->n_in; k++) nd->in_t[k] = net->val[nd->in_val[k]];
    hfc_nn_tensor *o = &net->val[i + 1];
    memset(o, 0, sizeof *o);
    int rc = nd->layer.ops->setup(nd->layer.state, nd->n_in, nd->in_t, o, net->arena);
    if (rc < 0) {
      char msg[512];
      snprintf(msg, sizeof msg, "%s", hfc_error_message());
      return hfc_error_set(rc, "layer '%s': %s", nd->name, msg);
    }
    o->data = hfc_nn_arena_floats(net->arena, o->numel);
    net->grad[i + 1] = *o;
    net->grad[i + 1].data = hfc_nn_arena_floats(net->arena, o->numel);
    if (!o->data || !net->grad[i + 1].data) return HFC_ENOMEM;
    if (o->numel > max_numel) max_numel = o->numel;
    if (nd->n_in > max_in) max_in = nd->n_in;
  }
  if (x->numel > max_numel) max_numel = x->numel;
  if (max_in > net->n_scratch) {
    free(net->scratch);
    net->n_scratch = 0;
    net->scratch = hfc__nn_calloc((size_t)max_in, sizeof *net->scratch);
    if (!net->scratch) return HFC_ENOMEM;
    net->n_scratch = max_in;
  }
  for (int k = 0; k < max_in; k++) {
    net->scratch[k] = hfc_nn_arena_floats(net->arena, max_numel);
    if (!net->scratch[k]) return HFC_ENOMEM;
  }
  memcpy(net->setup_shape, x->shape, sizeof net->setup_shape);
  net->ready = 1;
  return HFC_OK;
}

int hfc_nn_net_forward(hfc_nn_net *net, const hfc_nn_tensor *x, int train,
                       const hfc_nn_tensor **y) {
  HFC_RETURN_ERROR_IF(net->n_nodes == 0, HFC_EINVAL, "network has no layers");
  HFC_RETURN_ERROR_IF(x->ndim != net->in_shape1.ndim, HFC_EMISMATCH,
                      "network input has %d dimensions, expected %d", x->ndim, net->in_shape1.ndim);
  for (int d = 1; d < x->ndim; d++)
    HFC_RETURN_ERROR_IF(x->shape[d] != net->in_shape1.shape[d], HFC_EMISMATCH,
                        "network input has size %d in dimension %d, expected %d", x->shape[d], d,
                        net->in_shape1.shape[d]);
  if (!net->ready || memcmp(net->setup_shape, x->shape, sizeof net->setup_shape) != 0)
    HFC_FORWARD_IF_ERROR(net_setup(net, x));
  net->forwarded = 0;
  net->val[0].data = x->data;
  int last = out_node(net);
  for (int i = 0; i <= last; i++) {
    net_node *nd = &net->nodes[i];
    for (int k = 0; k < nd->n_in; k++) nd->in_t[k] = net->val[nd->in_val[k]];
    double t0 = net->profile ? wall_now() : 0.0;
    int rc = nd->layer.ops->forward(nd->layer.state, nd->n_in, nd->in_t, &net->val[i + 1], train);
    if (net->profile) nd->fwd_s += wall_now() - t0;
    if (rc < 0) {
      char msg[512];
      snprintf(msg, sizeof msg, "%s", hfc_error_message());
      return hfc_error_set(rc, "layer '%s': %s", nd->name, msg);
    }
  }
  net->forwarded = 1;
  if (y) *y = &net->val[last + 1];
  return HFC_OK;
}

int hfc_nn_net_backward(hfc_nn_net *net, const float *dy) {
  HFC_RETURN_ERROR_IF(!net->forwarded, HFC_EINVAL, "network backward without a forward pass");
  int last = out_node(net), nv = net->n_nodes + 1;
  memset(net->written, 0, sizeof(int) * (size_t)nv);
  memcpy(net->grad[last + 1].data, dy, sizeof(float) * net->grad[last + 1].numel);
  net->written[last + 1] = 1;
  for (int i = last; i >= 0; i--) {
    net_node *nd = &net->nodes[i];
    if (!net->written[i + 1]) continue;
    int n_scr = 0;
    for (int k = 0; k < nd->n_in; k++) {
      int v = nd->in_val[k];
      nd->in_t[k] = net->val[v];
      nd->din_t[k] = net->grad[v];
      if (!net->grad[v].data) continue; /* the input, without input gradients */
      if (net->written[v]) {
        nd->din_t[k].data = net->scratch[n_scr++];
      } else {
        net->written[v] = 1;
      }
    }
    double t0 = net->profile ? wall_now() : 0.0;
    int rc = nd->layer.ops->backward(nd->layer.state, nd->n_in, nd->in_t, &net->val[i + 1],
                                     &net->grad[i + 1], nd->din_t);
    if (rc < 0) {
      char msg[512];
      snprintf(msg, sizeof msg, "%s", hfc_error_message());
      return hfc_error_set(rc, "layer '%s': %s", nd->name, msg);
    }
    for (int k = 0; k < nd->n_in; k++) {
      int v = nd->in_val[k];
      float *g = net->grad[v].data, *s = nd->din_t[k].data;
      if (!g || s == g) continue;
      long n = (long)net->grad[v].numel;
#pragma omp parallel for simd schedule(static) if (n >= HFC__NN_PAR_MIN)
      for (long j = 0; j < n; j++) g[j] += s[j];
    }
    if (net->profile) nd->bwd_s += wall_now() - t0;
  }
  if (net->grad[0].data && !net->written[0])
    memset(net->grad[0].data, 0, sizeof(float) * net->grad[0].numel);
  return HFC_OK;
}

/* ---- config parser ---- */

#define MAX_TOKENS 64

int hfc_nn_net_parse(const char *text, const char *source, hfc_nn_net **out) {
  int rc = HFC_OK;
  *out = NULL;
  hfc_nn_net *net = NULL;
  const char *src = source ? source : "config";
  char *buf = hfc_strdup(text ? text : "");
  if (!buf) return HFC_ENOMEM;
  char *line = buf;
  int line_no = 0;
  const char *output = NULL;
  char output_buf[HFC_NN_NAME_MAX];
  char where[512];
  while (line) {
    char *next = strchr(line, '\n');
    if (next) *next++ = '\0';
    line_no++;
    snprintf(where, sizeof where, "%s:%d", src, line_no);
    char *hash = strchr(line, '#');
    if (hash) *hash = '\0';
    char *tok[MAX_TOKENS];
    int nt = 0;
    for (char *p = strtok(line, " \t\r"); p; p = strtok(NULL, " \t\r")) {
      if (nt == MAX_TOKENS)
        HFC_FAIL_GOTO(rc, out, HFC_EINVAL, "%s: more than %d words on a line", where, MAX_TOKENS);
      tok[nt++] = p;
    }
    line = next;
    if (nt == 0) continue;
    const char *kind = tok[0];
    const char *name = NULL, *in_list = NULL;
    hfc_nn_opt opts[MAX_TOKENS];
    const char *inputs[MAX_TOKENS];
    int n_opts = 0, n_inputs = 0;
    for (int i = 1; i < nt; i++) {
      char *eq = strchr(tok[i], '=');
      if (!eq) {
        inputs[n_inputs++] = tok[i];
        continue;
      }
      *eq = '\0';
      if (!*tok[i] || !eq[1])
        HFC_FAIL_GOTO(rc, out, HFC_EINVAL, "%s: '%s=%s' is not key=value", where, tok[i], eq + 1);
      if (strcmp(tok[i], "name") == 0) {
        name = eq + 1;
      } else if (strcmp(tok[i], "in") == 0) {
        in_list = eq + 1;
      } else {
        for (int k = 0; k < n_opts; k++)
          if (strcmp(opts[k].key, tok[i]) == 0)
            HFC_FAIL_GOTO(rc, out, HFC_EINVAL, "%s: option '%s' given twice", where, tok[i]);
        opts[n_opts].key = tok[i];
        opts[n_opts].value = eq + 1;
        opts[n_opts].used = 0;
        n_opts++;
      }
    }
    if (in_list) {
      if (n_inputs)
        HFC_FAIL_GOTO(rc, out, HFC_EINVAL, "%s: inputs given both by in= and by position", where);
      for (char *p = strtok((char *)in_list, ","); p; p = strtok(NULL, ",")) {
        if (n_inputs == MAX_TOKENS)
          HFC_FAIL_GOTO(rc, out, HFC_EINVAL, "%s: too many inputs", where);
        inputs[n_inputs++] = p;
      }
    }
    if (strcmp(kind, "input") == 0) {
      if (net) HFC_FAIL_GOTO(rc, out, HFC_EINVAL, "%s: a second 'input' line", where);
      if (n_inputs || name)
        HFC_FAIL_GOTO(rc, out, HFC_EINVAL, "%s: input takes only c= h= w= or f=", where);
      int shape[3] = {0, 0, 0}, ndim = 0;
      const char *keys[4] = {"c", "h", "w", "f"};
      int have[4] = {0, 0, 0, 0};
      for (int k = 0; k < n_opts; k++) {
        int which = -1;
        for (int j = 0; j < 4; j++)
          if (strcmp(opts[k].key, keys[j]) == 0) which = j;
        if (which < 0)
          HFC_FAIL_GOTO(rc, out, HFC_EINVAL, "%s: input: unknown option '%s'", where, opts[k].key);
        char *end;
        long v = strtol(opts[k].value, &end, 10);
        if (*end || v < 1 || v > (1 << 20))
          HFC_FAIL_GOTO(rc, out, HFC_EINVAL, "%s: input: %s=%s is not a size in [1, 1048576]",
                        where, opts[k].key, opts[k].value);
        have[which] = 1;
        if (which < 3)
          shape[which] = (int)v;
        else
          shape[0] = (int)v;
      }
      if (have[3] && !have[0] && !have[1] && !have[2]) {
        ndim = 1;
      } else if (!have[3] && have[0] && have[1] && have[2]) {
        ndim = 3;
      } else {
        HFC_FAIL_GOTO(rc, out, HFC_EINVAL, "%s: input needs c= h= w= (images) or f= (vectors)",
                      where);
      }
      HFC_CHECK_GOTO(rc, hfc_nn_net_create(ndim, shape, &net), out);
      continue;
    }
    if (!net)
      HFC_FAIL_GOTO(rc, out, HFC_EINVAL, "%s: the first line must be 'input c= h= w='", where);
    if (strcmp(kind, "output") == 0) {
      const char *o = name ? name : (n_inputs == 1 ? inputs[0] : NULL);
      if (!o || n_opts || (name && n_inputs))
        HFC_FAIL_GOTO(rc, out, HFC_EINVAL, "%s: output takes one layer name", where);
      if (find_value(net, o) <= 0)
        HFC_FAIL_GOTO(rc, out, HFC_EINVAL, "%s: output '%s' is not a layer above", where, o);
      snprintf(output_buf, sizeof output_buf, "%s", o);
      output = output_buf;
      continue;
    }
    HFC_CHECK_GOTO(rc, hfc_nn_net_add(net, kind, name, inputs, n_inputs, opts, n_opts, where), out);
  }
  if (!net) HFC_FAIL_GOTO(rc, out, HFC_EINVAL, "%s: no 'input' line", src);
  if (net->n_nodes == 0) HFC_FAIL_GOTO(rc, out, HFC_EINVAL, "%s: no layers", src);
  if (output) HFC_CHECK_GOTO(rc, hfc_nn_net_set_output(net, output), out);
  *out = net;
  net = NULL;
out:
  hfc_nn_net_free(net);
  free(buf);
  return rc;
}

int hfc_nn_net_load(const char *path, hfc_nn_net **out) {
  *out = NULL;
  uint8_t *buf = NULL;
  size_t n = 0;
  HFC_FORWARD_IF_ERROR(hfc_file_read_all(path, (size_t)16 << 20, &buf, &n));
  int rc;
  if (memchr(buf, '\0', n))
    rc = hfc_error_set(HFC_EFORMAT, "%s: not a text file (NUL byte)", path);
  else
    rc = hfc_nn_net_parse((const char *)buf, path, out);
  free(buf);
  return rc;
}
