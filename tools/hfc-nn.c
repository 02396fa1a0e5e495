/* hfc-nn: network configs, default initialisation, one forward/backward pass through a file of
 * weights and inputs (the PyTorch parity bench), and timing. A multi-command tool dispatching
 * from a table of {name, function, help} (STYLE.md). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <time.h>

#include "core/hfc_alloc.h"
#include "core/hfc_atomic.h"
#include "core/hfc_cli.h"
#include "core/hfc_error.h"
#include "core/hfc_file.h"
#include "io/hfc_safetensors.h"
#include "nn/hfc_nn_build.h"
#include "nn/hfc_nn_loss.h"
#include "nn/hfc_nn_net.h"
#include "nn/hfc_nn_optim.h"

/* ------------------------------------------------------------------------------ helpers */

/* Re-records the current error as "<path>: <message>" (library messages about a tensor do not
 * name the file they came from). */
static int name_file(int rc, const char *path) {
  char msg[1024];
  snprintf(msg, sizeof msg, "%s", hfc_error_message());
  return hfc_error_set(rc, "%s: %s", path, msg);
}

static double now_s(void) {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

static double peak_rss_mb(void) {
  struct rusage ru;
  getrusage(RUSAGE_SELF, &ru);
  return (double)ru.ru_maxrss / 1024.0; /* Linux: kilobytes */
}

/* Reads a config, optionally forcing every conv layer onto one backend by appending
 * "backend=<name>" to its line (the config's own choice is replaced). *out owned by the caller. */
static int load_net(const char *path, const char *backend, hfc_nn_net **out) {
  if (!backend) return hfc_nn_net_load(path, out);
  char *text = NULL, *edited = NULL;
  size_t n = 0;
  int rc = HFC_OK;
  HFC_CHECK_GOTO(rc, hfc_file_read_all(path, 16u << 20, (uint8_t **)&text, &n), out);
  size_t lines = 1;
  for (size_t i = 0; i < n; i++) lines += text[i] == '\n';
  size_t cap = n + lines * (strlen(backend) + 16) + 1;
  HFC_NEW_ARRAY(edited, cap);
  if (!edited) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "%s: out of memory", path);
  size_t k = 0;
  for (size_t i = 0; i < n;) {
    size_t e = i;
    while (e < n && text[e] != '\n') e++;
    size_t len = e - i, code = 0;
    while (code < len && text[i + code] != '#') code++;
    size_t s = 0;
    while (s < code && (text[i + s] == ' ' || text[i + s] == '\t')) s++;
    memcpy(edited + k, text + i, code);
    k += code;
    if (code - s >= 5 && strncmp(text + i + s, "conv", 4) == 0 &&
        (text[i + s + 4] == ' ' || text[i + s + 4] == '\t'))
      k += (size_t)sprintf(edited + k, " backend=%s", backend);
    memcpy(edited + k, text + i + code, len - code);
    k += len - code;
    edited[k++] = '\n';
    i = e + 1;
  }
  edited[k] = 0;
  /* A config that already names a backend now has it twice; drop the earlier ones. */
  for (char *line = edited; *line;) {
    char *eol = strchr(line, '\n');
    char *last = NULL, *p = line;
    while ((p = strstr(p, "backend=")) && p < eol) last = p, p += 8;
    for (p = line; (p = strstr(p, "backend=")) && p < eol && p != last;) {
      char *q = p;
      while (q < eol && *q != ' ' && *q != '\t') *q++ = ' ';
      p = q;
    }
    line = eol + 1;
  }
  rc = hfc_nn_net_parse(edited, path, out);
out:
  free(text);
  free(edited);
  return rc;
}

/* Parses the "input c= h= w=" / "input f=" statement of a config file (the first statement). */
static int config_input_shape(const char *path, int *ndim, int shape[HFC_NN_MAX_DIMS]) {
  char *text = NULL;
  size_t n = 0;
  HFC_FORWARD_IF_ERROR(hfc_file_read_all(path, 16u << 20, (uint8_t **)&text, &n));
  int c = 0, h = 0, w = 0, f = 0, rc = HFC_OK;
  char *p = text;
  for (;;) {
    while (*p == ' ' || *p == '\t' || *p == '\n' || *p == '\r') p++;
    if (*p == '#') {
      while (*p && *p != '\n') p++;
      continue;
    }
    break;
  }
  if (sscanf(p, "input c=%d h=%d w=%d", &c, &h, &w) == 3) {
    *ndim = 4;
    shape[1] = c, shape[2] = h, shape[3] = w;
  } else if (sscanf(p, "input f=%d", &f) == 1) {
    *ndim = 2;
    shape[1] = f;
  } else {
    rc = hfc_error_set(HFC_EFORMAT, "%s: the first statement is not 'input c=C h=H w=W'", path);
  }
  free(text);
  return rc;
}

/* ------------------------------------------------------------------------------ config */

static struct {
  int resnet, width, in, outputs, unet, depth, base, out, gn;
  const char *size, *output;
} cfg_cmd = {0, 64, 3, 1000, 0, 4, 32, 32, 0, NULL, NULL};

static const hfc_opt CONFIG_OPTS[] = {
    {"resnet", 0, HFC_OPT_INT, &cfg_cmd.resnet, "D", "ResNet of depth 18, 34 or 50", NULL, 18, 50},
    {"width", 0, HFC_OPT_INT, &cfg_cmd.width, "W", "ResNet stem width (64)", NULL, 1, 4096},
    {"in", 0, HFC_OPT_INT, &cfg_cmd.in, "C", "input channels (3)", NULL, 1, 4096},
    {"outputs", 0, HFC_OPT_INT, &cfg_cmd.outputs, "N", "ResNet fc outputs, 0 = none (1000)", NULL,
     0, 1 << 24},
    {"unet", 0, HFC_OPT_FLAG, &cfg_cmd.unet, NULL, "the U-Net of METHOD.md", NULL, 0, 0},
    {"depth", 0, HFC_OPT_INT, &cfg_cmd.depth, "D", "U-Net down-samplings (4)", NULL, 1, 12},
    {"base", 0, HFC_OPT_INT, &cfg_cmd.base, "B", "U-Net level-0 channels (32)", NULL, 1, 4096},
    {"out", 0, HFC_OPT_INT, &cfg_cmd.out, "C", "U-Net output maps (32)", NULL, 1, 4096},
    {"gn", 0, HFC_OPT_INT, &cfg_cmd.gn, "G", "U-Net group norm with G groups, 0 = batch norm (0)",
     NULL, 0, 4096},
    {"size", 0, HFC_OPT_STRING, &cfg_cmd.size, "HxW", "input size (224x224 ResNet, 256x256 U-Net)",
     NULL, 0, 0},
    {"output", 'o', HFC_OPT_STRING, &cfg_cmd.output, "NET.cfg", "config file to write", NULL, 0, 0},
    {0}};

static const hfc_tool CONFIG_TOOL = {
    "hfc-nn config",
    "write the config of a standard network",
    "hfc-nn config (--resnet 18|34|50 [--width W] [--in C] [--outputs N] | --unet [--depth D] "
    "[--base B] [--out C] [--gn G]) [--size HxW] -o NET.cfg",
    "ResNets follow torchvision's layout and parameter names; the U-Net is METHOD.md's\n"
    "encoder/decoder (docs/nn.md, \"Builders\").",
    "hfc-nn config --resnet 18 --width 64 --outputs 30 --size 128x128 -o resnet18.cfg",
    CONFIG_OPTS,
    0,
    0};

static int cmd_config(int argc, char **argv) {
  int argi, rc = hfc_cli_parse(&CONFIG_TOOL, argc, argv, &argi);
  if (rc) return hfc_cli_exit(&CONFIG_TOOL, rc);
  int h = 0, w = 0;
  if (!cfg_cmd.output)
    return hfc_cli_exit(&CONFIG_TOOL, hfc_error_set(HFC_EINVAL, "-o NET.cfg is required"));
  if (!!cfg_cmd.resnet == !!cfg_cmd.unet)
    return hfc_cli_exit(&CONFIG_TOOL, hfc_error_set(HFC_EINVAL, "give one of --resnet and --unet"));
  if (cfg_cmd.resnet && cfg_cmd.resnet != 18 && cfg_cmd.resnet != 34 && cfg_cmd.resnet != 50)
    return hfc_cli_exit(&CONFIG_TOOL,
                        hfc_error_set(HFC_EINVAL, "--resnet %d: depth must be 18, 34 or 50",
                                      cfg_cmd.resnet));
  if (cfg_cmd.size) {
    char tail = 0;
    if (sscanf(cfg_cmd.size, "%dx%d%c", &h, &w, &tail) != 2 || h < 1 || w < 1)
      return hfc_cli_exit(&CONFIG_TOOL,
                          hfc_error_set(HFC_EINVAL, "--size %s: expected HxW, e.g. 128x128",
                                        cfg_cmd.size));
  }
  char *text = NULL;
  if (cfg_cmd.resnet) {
    hfc_nn_resnet_opts o = hfc_nn_resnet_defaults(cfg_cmd.resnet);
    o.width = cfg_cmd.width;
    o.in_channels = cfg_cmd.in;
    o.n_outputs = cfg_cmd.outputs;
    if (h) o.input_h = h, o.input_w = w;
    rc = hfc_nn_resnet_config(&o, &text);
  } else {
    hfc_nn_unet_opts o = hfc_nn_unet_defaults();
    o.depth = cfg_cmd.depth;
    o.base = cfg_cmd.base;
    o.in_channels = cfg_cmd.in;
    o.out_channels = cfg_cmd.out;
    o.group_norm = cfg_cmd.gn;
    if (h) o.input_h = h, o.input_w = w;
    rc = hfc_nn_unet_config(&o, &text);
  }
  if (rc) return hfc_cli_exit(&CONFIG_TOOL, rc);
  rc = hfc_atomic_write_buffer(cfg_cmd.output, text, strlen(text));
  free(text);
  return rc ? hfc_cli_fail(&CONFIG_TOOL) : 0;
}

/* ------------------------------------------------------------------------------ init */

static struct {
  int seed;
  const char *output;
} init_cmd = {0, NULL};

static const hfc_opt INIT_OPTS[] = {
    {"seed", 0, HFC_OPT_INT, &init_cmd.seed, "S", "random seed (0)", NULL, 0, 2147483647},
    {"output", 'o', HFC_OPT_STRING, &init_cmd.output, "W.safetensors", "weights file to write",
     NULL, 0, 0},
    {0}};

static const hfc_tool INIT_TOOL = {
    "hfc-nn init",
    "PyTorch's default initialisation of a network, as safetensors",
    "hfc-nn init NET.cfg --seed S -o W.safetensors",
    "Every conv/linear weight and bias is drawn from U(-1/sqrt(fan_in), 1/sqrt(fan_in));\n"
    "norm weights 1, biases 0, running_var 1, running_mean 0, num_batches_tracked 0 (I64).\n"
    "Tensors carry the PyTorch state_dict names.",
    "hfc-nn init resnet18.cfg --seed 1 -o resnet18.safetensors",
    INIT_OPTS,
    1,
    1};

/* Appends every parameter and buffer of net (prefix + name) to e; names are formatted into
 * names[i] (caller-owned, HFC_NN_NAME_MAX + 16 each). which: 0 all, 1 gradients of trainable
 * parameters, 2 running statistics. Returns the count written. */
static size_t param_entries(hfc_nn_net *net, int which, const char *prefix, hfc_st_entry *e,
                            char (*names)[HFC_NN_NAME_MAX + 16]) {
  size_t k = 0;
  for (int i = 0; i < hfc_nn_net_n_params(net); i++) {
    hfc_nn_param *p = hfc_nn_net_param(net, i);
    if (which == 1 && !p->trainable) continue;
    if (which == 2 && (p->trainable || !p->value)) continue;
    snprintf(names[k], sizeof names[k], "%s%s", prefix, p->name);
    e[k].name = names[k];
    e[k].n_dims = p->ndim;
    for (int d = 0; d < p->ndim; d++) e[k].shape[d] = p->shape[d];
    if (p->value_i64) {
      e[k].dtype = HFC_ST_I64;
      e[k].data = p->value_i64;
    } else {
      e[k].dtype = HFC_ST_F32;
      e[k].data = which == 1 ? p->grad : p->value;
    }
    k++;
  }
  return k;
}

static int cmd_init(int argc, char **argv) {
  int argi, rc = hfc_cli_parse(&INIT_TOOL, argc, argv, &argi);
  if (rc) return hfc_cli_exit(&INIT_TOOL, rc);
  if (!init_cmd.output)
    return hfc_cli_exit(&INIT_TOOL, hfc_error_set(HFC_EINVAL, "-o W.safetensors is required"));
  hfc_nn_net *net = NULL;
  hfc_st_entry *e = NULL;
  char(*names)[HFC_NN_NAME_MAX + 16] = NULL;
  HFC_CHECK_GOTO(rc, hfc_nn_net_load(argv[argi], &net), out);
  hfc_nn_net_init_default(net, (uint64_t)init_cmd.seed);
  size_t np = (size_t)hfc_nn_net_n_params(net);
  e = hfc_calloc_array(np ? np : 1, sizeof *e);
  names = hfc_calloc_array(np ? np : 1, sizeof *names);
  if (!e || !names) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "out of memory");
  size_t n = param_entries(net, 0, "", e, names);
  hfc_st_meta meta[1] = {{"format", "pt"}};
  HFC_CHECK_GOTO(rc, hfc_safetensors_write(init_cmd.output, e, n, meta, 1), out);
out:
  free(e);
  free(names);
  hfc_nn_net_free(net);
  return rc < 0 ? hfc_cli_fail(&INIT_TOOL) : 0;
}

/* ------------------------------------------------------------------------------ run */

static struct {
  const char *weights, *output;
  int eval, backend;
} run_cmd;

static const char *const BACKENDS[] = {NULL, "ref", "dnnl"};

static const hfc_opt RUN_OPTS[] = {
    {"weights", 'w', HFC_OPT_STRING, &run_cmd.weights, "IN.safetensors",
     "every parameter and buffer under its name, plus \"input\" and \"dy\"", NULL, 0, 0},
    {"output", 'o', HFC_OPT_STRING, &run_cmd.output, "OUT.safetensors", "results file to write",
     NULL, 0, 0},
    {"eval", 0, HFC_OPT_FLAG, &run_cmd.eval, NULL,
     "forward in eval mode (running statistics), default train mode", NULL, 0, 0},
    {"backend", 0, HFC_OPT_CHOICE, &run_cmd.backend, "NAME",
     "convolution backend for every conv layer (default: the config's, else the build's fastest)",
     "default|ref|dnnl", 0, 0},
    {0}};

static const hfc_tool RUN_TOOL = {
    "hfc-nn run",
    "one forward and backward pass with given weights, input and output gradient",
    "hfc-nn run NET.cfg --weights IN.safetensors -o OUT.safetensors [--eval] [--backend ref|dnnl]",
    "IN holds every parameter and buffer of the network (PyTorch names, exact shapes), the\n"
    "tensor \"input\" {n, c, h, w} and \"dy\" = dL/doutput (the output's shape). The forward runs\n"
    "in train mode (batch statistics) unless --eval, then the backward from dy. OUT gets\n"
    "\"output\", \"grad.<param>\" for every trainable parameter and \"state.<name>\" for the\n"
    "updated running statistics (bn running_mean, running_var).",
    "hfc-nn run resnet18.cfg --weights in.safetensors -o ours.safetensors",
    RUN_OPTS,
    1,
    1};

static int check_finite(const float *x, size_t n, const char *path, const char *name) {
  for (size_t i = 0; i < n; i++)
    HFC_RETURN_ERROR_IF(!isfinite(x[i]), HFC_EINVAL,
                        "%s: tensor \"%s\" has a non-finite value at index %zu", path, name, i);
  return HFC_OK;
}

/* Reads tensor name as float32 with the given shape (first dimension free when batch_free). */
static int read_activation(const hfc_safetensors_file *f, const char *path, const char *name,
                           int ndim, const int *shape, int batch_free, hfc_nn_tensor *t) {
  const hfc_st_entry *e = hfc_safetensors_find(f, name);
  HFC_RETURN_ERROR_IF(!e, HFC_ENOENT, "%s: tensor \"%s\" is not in the file", path, name);
  HFC_RETURN_ERROR_IF(e->n_dims != ndim, HFC_EMISMATCH,
                      "%s: tensor \"%s\" has %d dimensions, expected %d", path, name, e->n_dims,
                      ndim);
  int sh[HFC_NN_MAX_DIMS];
  for (int d = 0; d < ndim; d++) {
    HFC_RETURN_ERROR_IF(e->shape[d] < 1 || e->shape[d] > (1 << 30), HFC_EMISMATCH,
                        "%s: tensor \"%s\" has size %lld in dimension %d", path, name,
                        (long long)e->shape[d], d);
    HFC_RETURN_ERROR_IF((d > 0 || !batch_free) && e->shape[d] != shape[d], HFC_EMISMATCH,
                        "%s: tensor \"%s\" has size %lld in dimension %d, expected %d", path, name,
                        (long long)e->shape[d], d, shape[d]);
    sh[d] = (int)e->shape[d];
  }
  HFC_FORWARD_IF_ERROR(hfc_nn_tensor_alloc(t, ndim, sh));
  int rc = hfc_safetensors_to_f32(f, name, NULL, 0, t->data);
  if (rc) return name_file(rc, path);
  return check_finite(t->data, t->numel, path, name);
}

/* Copies every parameter and buffer of net from f, checking presence, shape and finiteness of
 * all of them before the network is touched (a half-loaded network is never used anyway). */
static int load_params(hfc_nn_net *net, const hfc_safetensors_file *f, const char *path) {
  for (int i = 0; i < hfc_nn_net_n_params(net); i++) {
    hfc_nn_param *p = hfc_nn_net_param(net, i);
    int64_t shape[HFC_NN_MAX_DIMS];
    for (int d = 0; d < p->ndim; d++) shape[d] = p->shape[d];
    int rc = p->value_i64 ? hfc_safetensors_to_i64(f, p->name, shape, p->ndim, p->value_i64)
                          : hfc_safetensors_to_f32(f, p->name, shape, p->ndim, p->value);
    if (rc) return name_file(rc, path);
    if (p->value) HFC_FORWARD_IF_ERROR(check_finite(p->value, p->numel, path, p->name));
  }
  return HFC_OK;
}

static int cmd_run(int argc, char **argv) {
  int argi, rc = hfc_cli_parse(&RUN_TOOL, argc, argv, &argi);
  if (rc) return hfc_cli_exit(&RUN_TOOL, rc);
  if (!run_cmd.weights || !run_cmd.output)
    return hfc_cli_exit(&RUN_TOOL, hfc_error_set(HFC_EINVAL, "--weights and -o are required"));
  const char *cfg = argv[argi], *wpath = run_cmd.weights;
  hfc_nn_net *net = NULL;
  hfc_safetensors_file *f = NULL;
  hfc_nn_tensor x = {0}, dy = {0};
  hfc_st_entry *e = NULL;
  char(*names)[HFC_NN_NAME_MAX + 16] = NULL;
  int ndim = 0, shape[HFC_NN_MAX_DIMS] = {0};
  HFC_CHECK_GOTO(rc, load_net(cfg, BACKENDS[run_cmd.backend], &net), out);
  HFC_CHECK_GOTO(rc, config_input_shape(cfg, &ndim, shape), out);
  HFC_CHECK_GOTO(rc, hfc_safetensors_read(wpath, &f), out);
  HFC_CHECK_GOTO(rc, load_params(net, f, wpath), out);
  HFC_CHECK_GOTO(rc, read_activation(f, wpath, "input", ndim, shape, 1, &x), out);
  const hfc_nn_tensor *y1 = hfc_nn_net_output_shape(net);
  int yshape[HFC_NN_MAX_DIMS];
  for (int d = 0; d < y1->ndim; d++) yshape[d] = y1->shape[d];
  yshape[0] = x.shape[0];
  HFC_CHECK_GOTO(rc, read_activation(f, wpath, "dy", y1->ndim, yshape, 0, &dy), out);
  const hfc_nn_tensor *y = NULL;
  HFC_CHECK_GOTO(rc, hfc_nn_net_forward(net, &x, !run_cmd.eval, &y), out);
  hfc_nn_net_zero_grad(net);
  HFC_CHECK_GOTO(rc, hfc_nn_net_backward(net, dy.data), out);
  size_t np = (size_t)hfc_nn_net_n_params(net);
  e = hfc_calloc_array(2 * np + 1, sizeof *e);
  names = hfc_calloc_array(2 * np + 1, sizeof *names);
  if (!e || !names) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "out of memory");
  e[0].name = "output";
  e[0].dtype = HFC_ST_F32;
  e[0].n_dims = y->ndim;
  for (int d = 0; d < y->ndim; d++) e[0].shape[d] = y->shape[d];
  e[0].data = y->data;
  size_t n = 1;
  n += param_entries(net, 1, "grad.", e + n, names + n);
  n += param_entries(net, 2, "state.", e + n, names + n);
  HFC_CHECK_GOTO(rc, hfc_safetensors_write(run_cmd.output, e, n, NULL, 0), out);
out:
  free(e);
  free(names);
  hfc_nn_tensor_free(&x);
  hfc_nn_tensor_free(&dy);
  hfc_safetensors_free(f);
  hfc_nn_net_free(net);
  return rc < 0 ? hfc_cli_fail(&RUN_TOOL) : 0;
}

/* ------------------------------------------------------------------------------ bench */

static struct {
  int batch, steps, infer, backend, profile;
} bench_cmd = {1, 5, 0, 0, 0};

static const hfc_opt BENCH_OPTS[] = {
    {"batch", 'b', HFC_OPT_INT, &bench_cmd.batch, "B", "batch size (1)", NULL, 1, 1 << 20},
    {"steps", 's', HFC_OPT_INT, &bench_cmd.steps, "S", "timed steps after 2 warm-up steps (5)",
     NULL, 1, 1 << 20},
    {"infer", 0, HFC_OPT_FLAG, &bench_cmd.infer, NULL,
     "time inference (eval-mode forward) instead of a training step", NULL, 0, 0},
    {"backend", 0, HFC_OPT_CHOICE, &bench_cmd.backend, "NAME",
     "convolution backend for every conv layer (default: the config's, else the build's fastest)",
     "default|ref|dnnl", 0, 0},
    {"profile", 0, HFC_OPT_FLAG, &bench_cmd.profile, NULL,
     "also print the time per layer kind (forward, backward) and of the optimiser", NULL, 0, 0},
    {0}};

static const hfc_tool BENCH_TOOL = {
    "hfc-nn bench",
    "time training steps or inference on random data",
    "hfc-nn bench NET.cfg --batch B --steps S [--infer] [--backend ref|dnnl] [--threads T]",
    "A training step is zero_grad, forward (train mode), MSE loss against zeros, backward and\n"
    "an Adam update (lr 1e-3), as bench/nncfg_torch.py times PyTorch. Prints\n"
    "\"train_s=<seconds per step>\" or \"infer_s=<seconds per forward>\" and \"peak_rss_mb=<MB>\"\n"
    "(getrusage maximum resident set size of the process).",
    "hfc-nn bench resnet18.cfg --batch 8 --steps 5 --threads 2",
    BENCH_OPTS,
    1,
    1};

typedef struct kind_time {
  const char *kind;
  double fwd, bwd;
} kind_time;

static void print_profile(hfc_nn_net *net, int steps, double optim_s, double loss_s,
                          double total_s) {
  kind_time kt[32];
  int nk = 0;
  double sum = 0.0;
  for (int i = 0; i < hfc_nn_net_n_layers(net); i++) {
    const char *kind;
    double f, b;
    if (hfc_nn_net_layer_info(net, i, NULL, &kind, &f, &b)) continue;
    int k = 0;
    while (k < nk && strcmp(kt[k].kind, kind) != 0) k++;
    if (k == nk) {
      if (nk == 32) continue;
      kt[nk].kind = kind, kt[nk].fwd = kt[nk].bwd = 0.0, nk++;
    }
    kt[k].fwd += f, kt[k].bwd += b;
    sum += f + b;
  }
  printf("profile: per step, ms (share of the step)\n");
  for (int k = 0; k < nk; k++)
    printf("profile %-10s forward %9.3f  backward %9.3f  (%5.1f%%)\n", kt[k].kind,
           1e3 * kt[k].fwd / steps, 1e3 * kt[k].bwd / steps,
           100.0 * (kt[k].fwd + kt[k].bwd) / total_s);
  printf("profile %-10s %9.3f  (%5.1f%%)\n", "optimiser", 1e3 * optim_s / steps,
         100.0 * optim_s / total_s);
  printf("profile %-10s %9.3f  (%5.1f%%)\n", "loss+zero", 1e3 * loss_s / steps,
         100.0 * loss_s / total_s);
  printf("profile %-10s %9.3f\n", "layers", 1e3 * sum / steps);
}

static int cmd_bench(int argc, char **argv) {
  int argi, rc = hfc_cli_parse(&BENCH_TOOL, argc, argv, &argi);
  if (rc) return hfc_cli_exit(&BENCH_TOOL, rc);
  const char *cfg = argv[argi];
  hfc_nn_net *net = NULL;
  hfc_nn_optim *opt = NULL;
  hfc_nn_optim_param *op = NULL;
  hfc_nn_tensor x = {0};
  float *target = NULL, *dy = NULL;
  int ndim = 0, shape[HFC_NN_MAX_DIMS] = {0};
  HFC_CHECK_GOTO(rc, load_net(cfg, BACKENDS[bench_cmd.backend], &net), out);
  HFC_CHECK_GOTO(rc, config_input_shape(cfg, &ndim, shape), out);
  hfc_nn_net_init_default(net, 1);
  shape[0] = bench_cmd.batch;
  HFC_CHECK_GOTO(rc, hfc_nn_tensor_alloc(&x, ndim, shape), out);
  /* Deterministic pseudo-random input in [-1, 1): the values do not change the work done. */
  uint64_t s = 0x9E3779B97F4A7C15ull;
  for (size_t i = 0; i < x.numel; i++) {
    s = s * 6364136223846793005ull + 1442695040888963407ull;
    x.data[i] = (float)((double)(s >> 11) / 9007199254740992.0 * 2.0 - 1.0);
  }
  const hfc_nn_tensor *y = NULL;
  size_t ny = hfc_nn_net_output_shape(net)->numel * (size_t)bench_cmd.batch;
  HFC_NEW_ZEROED(target, ny);
  HFC_NEW_ZEROED(dy, ny);
  int np = hfc_nn_net_n_params(net), nt = 0;
  op = hfc_calloc_array((size_t)np + 1, sizeof *op);
  if (!target || !dy || !op) HFC_FAIL_GOTO(rc, out, HFC_ENOMEM, "out of memory");
  for (int i = 0; i < np; i++) {
    hfc_nn_param *p = hfc_nn_net_param(net, i);
    if (p->trainable) op[nt++] = hfc_nn_optim_param_make(p->name, p->value, p->grad, p->numel);
  }
  hfc_nn_optim_opts oo = hfc_nn_optim_defaults(HFC_NN_ADAM);
  HFC_CHECK_GOTO(rc, hfc_nn_optim_create(&oo, op, (size_t)nt, &opt), out);
  double optim_s = 0.0, loss_s = 0.0, t_start = 0.0;
  int total = bench_cmd.steps + 2;
  for (int it = 0; it < total; it++) {
    if (it == 2) {
      if (bench_cmd.profile) hfc_nn_net_set_profile(net, 1);
      optim_s = loss_s = 0.0;
      t_start = now_s();
    }
    if (bench_cmd.infer) {
      HFC_CHECK_GOTO(rc, hfc_nn_net_forward(net, &x, 0, &y), out);
      continue;
    }
    double t0 = now_s();
    hfc_nn_net_zero_grad(net);
    double t1 = now_s();
    HFC_CHECK_GOTO(rc, hfc_nn_net_forward(net, &x, 1, &y), out);
    double t2 = now_s();
    float loss = 0.0f;
    HFC_CHECK_GOTO(rc, hfc_nn_loss_mse(y->data, target, y->numel, 1.0f, &loss, dy), out);
    double t3 = now_s();
    HFC_CHECK_GOTO(rc, hfc_nn_net_backward(net, dy), out);
    double t4 = now_s();
    HFC_CHECK_GOTO(rc, hfc_nn_optim_step(opt, oo.lr), out);
    double t5 = now_s();
    optim_s += t5 - t4;
    loss_s += (t1 - t0) + (t3 - t2);
  }
  double dt = (now_s() - t_start) / bench_cmd.steps;
  printf("%s=%.6f\n", bench_cmd.infer ? "infer_s" : "train_s", dt);
  printf("peak_rss_mb=%.1f\n", peak_rss_mb());
  if (bench_cmd.profile) print_profile(net, bench_cmd.steps, optim_s, loss_s, dt * bench_cmd.steps);
out:
  hfc_nn_optim_free(opt);
  free(op);
  free(target);
  free(dy);
  hfc_nn_tensor_free(&x);
  hfc_nn_net_free(net);
  if (fflush(stdout) != 0 && rc == 0) rc = hfc_error_set(HFC_EIO, "cannot write to stdout");
  return rc < 0 ? hfc_cli_fail(&BENCH_TOOL) : 0;
}

/* ------------------------------------------------------------------------------ dispatch */

typedef struct command {
  const char *name;
  int (*function)(int argc, char **argv);
  const char *help;
} command;

static const command COMMANDS[] = {
    {"config", cmd_config, "write the config of a ResNet or U-Net"},
    {"init", cmd_init, "PyTorch default initialisation -> safetensors"},
    {"run", cmd_run, "one forward/backward pass from a weights+input file"},
    {"bench", cmd_bench, "time training steps or inference"},
    {NULL, NULL, NULL}};

static void usage(FILE *to) {
  fprintf(to,
          "hfc-nn: networks from config files (docs/nn.md)\n\n"
          "usage: hfc-nn COMMAND [options]   (hfc-nn COMMAND --help for each)\n\ncommands:\n");
  for (const command *c = COMMANDS; c->name; c++) fprintf(to, "  %-8s %s\n", c->name, c->help);
  fprintf(to, "\nexample:\n  hfc-nn config --resnet 18 --outputs 30 --size 128x128 -o r18.cfg\n"
              "  hfc-nn bench r18.cfg --batch 8 --steps 5 --threads 2\n");
}

int main(int argc, char **argv) {
  if (argc < 2) {
    usage(stderr);
    return 2;
  }
  if (strcmp(argv[1], "--help") == 0 || strcmp(argv[1], "-h") == 0) {
    usage(stdout);
    return 0;
  }
  for (const command *c = COMMANDS; c->name; c++)
    if (strcmp(argv[1], c->name) == 0) return c->function(argc - 1, argv + 1);
  fprintf(stderr, "hfc-nn: unknown command '%s' (hfc-nn --help lists them)\n", argv[1]);
  return 2;
}
