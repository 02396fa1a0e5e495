/* The oneDNN convolution backend (hfc_nn_conv.h), through oneDNN's C API.
 *
 * oneDNN picks blocked memory formats that its JIT kernels are fast on ("any"); our tensors stay
 * NCHW / OIHW at the API, so each call reorders in and out of the chosen formats. The reorder
 * primitives, the blocked buffers and the scratchpad are all made when the plan is created, so
 * that a training step allocates nothing. Built only when CMake finds oneDNN (HFC_HAVE_DNNL). */
#include "nn/hfc_nn_conv.h"

#ifdef HFC_HAVE_DNNL

#include <dnnl.h>
#include <omp.h>
#include <pthread.h>
#include <stdlib.h>
#include <string.h>

#include "core/hfc_alloc.h"
#include "core/hfc_error.h"

/* One process-wide CPU engine: creating one per plan costs milliseconds and they are
 * interchangeable. */
static dnnl_engine_t g_engine;
static dnnl_status_t g_engine_status = dnnl_runtime_error;
static pthread_once_t g_engine_once = PTHREAD_ONCE_INIT;

static void engine_init(void) { g_engine_status = dnnl_engine_create(&g_engine, dnnl_cpu, 0); }

/* A tensor that may need converting between our plain layout and oneDNN's chosen one. */
typedef struct conv_io {
  dnnl_memory_t user;    /* plain layout, data handle set per call */
  dnnl_memory_t inner;   /* chosen layout; == user when they agree */
  dnnl_primitive_t to;   /* user -> inner, or NULL */
  dnnl_primitive_t from; /* inner -> user, or NULL */
  void *buffer;          /* owned storage of inner when it differs */
} conv_io;

struct hfc_nn_conv_plan {
  hfc_nn_conv2d_shape s;
  int n_threads;
  dnnl_stream_t stream;
  dnnl_primitive_t fwd, bwd_data, bwd_weights;
  /* forward */
  conv_io f_src, f_wei, f_dst;
  dnnl_memory_t f_bias;
  /* backward data */
  conv_io d_diff_dst, d_wei, d_diff_src;
  /* backward weights */
  conv_io w_src, w_diff_dst, w_diff_wei;
  dnnl_memory_t w_diff_bias;
  dnnl_memory_t scratch;
  void *scratch_buffer;
  /* The primitives are made with a bias, so a call without one passes zeros, and a weights
   * gradient without a bias gradient writes it here. */
  float *zero_bias, *spare_db;
};

#define DNNL_TRY(rc, call, label)                                                              \
  do {                                                                                         \
    dnnl_status_t st_ = (call);                                                                \
    if (st_ != dnnl_success) HFC_FAIL_GOTO(rc, label, HFC_EINTERNAL, "oneDNN: %s failed (status %d)", \
                                            #call, (int)st_);                                  \
  } while (0)

static void io_destroy(conv_io *io) {
  if (io->to) dnnl_primitive_destroy(io->to);
  if (io->from) dnnl_primitive_destroy(io->from);
  if (io->inner && io->inner != io->user) dnnl_memory_destroy(io->inner);
  if (io->user) dnnl_memory_destroy(io->user);
  free(io->buffer);
  memset(io, 0, sizeof *io);
}

static int reorder_create(const dnnl_memory_desc_t *a, const dnnl_memory_desc_t *b,
                          dnnl_primitive_t *out) {
  int rc = HFC_OK;
  dnnl_primitive_desc_t pd = NULL;
  DNNL_TRY(rc, dnnl_reorder_primitive_desc_create(&pd, a, g_engine, b, g_engine, NULL), out);
  DNNL_TRY(rc, dnnl_primitive_create(out, pd), out);
out:
  if (pd) dnnl_primitive_desc_destroy(pd);
  return rc;
}

/* Sets up io for the plain descriptor user_md and the primitive's chosen descriptor chosen.
 * dir_in: data flows user -> inner before the primitive; dir_out: inner -> user after. */
static int io_create(conv_io *io, const dnnl_memory_desc_t *user_md,
                     const dnnl_memory_desc_t *chosen, int dir_in, int dir_out) {
  int rc = HFC_OK;
  memset(io, 0, sizeof *io);
  DNNL_TRY(rc, dnnl_memory_create(&io->user, user_md, g_engine, DNNL_MEMORY_NONE), fail);
  if (dnnl_memory_desc_equal(user_md, chosen)) {
    io->inner = io->user;
    return HFC_OK;
  }
  size_t bytes = dnnl_memory_desc_get_size(chosen);
  io->buffer = hfc_malloc_array(bytes ? bytes : 1, 1);
  if (!io->buffer) {
    rc = HFC_ENOMEM;
    goto fail;
  }
  DNNL_TRY(rc, dnnl_memory_create(&io->inner, chosen, g_engine, io->buffer), fail);
  if (dir_in) HFC_CHECK_GOTO(rc, reorder_create(user_md, chosen, &io->to), fail);
  if (dir_out) HFC_CHECK_GOTO(rc, reorder_create(chosen, user_md, &io->from), fail);
  return HFC_OK;
fail:
  io_destroy(io);
  return rc;
}

static int run_reorder(hfc_nn_conv_plan *p, dnnl_primitive_t r, dnnl_memory_t a, dnnl_memory_t b) {
  dnnl_exec_arg_t args[2] = {{DNNL_ARG_FROM, a}, {DNNL_ARG_TO, b}};
  dnnl_status_t st = dnnl_primitive_execute(r, p->stream, 2, args);
  HFC_RETURN_ERROR_IF(st != dnnl_success, HFC_EINTERNAL, "oneDNN: reorder failed (status %d)",
                      (int)st);
  return HFC_OK;
}

/* Points io's plain memory at data and converts it in when the layouts differ. */
static int io_in(hfc_nn_conv_plan *p, conv_io *io, const void *data) {
  dnnl_status_t st = dnnl_memory_set_data_handle(io->user, (void *)data);
  HFC_RETURN_ERROR_IF(st != dnnl_success, HFC_EINTERNAL, "oneDNN: set_data_handle failed");
  if (io->to) HFC_FORWARD_IF_ERROR(run_reorder(p, io->to, io->user, io->inner));
  return HFC_OK;
}

static int io_bind_out(conv_io *io, void *data) {
  dnnl_status_t st = dnnl_memory_set_data_handle(io->user, data);
  HFC_RETURN_ERROR_IF(st != dnnl_success, HFC_EINTERNAL, "oneDNN: set_data_handle failed");
  return HFC_OK;
}

static int io_out(hfc_nn_conv_plan *p, conv_io *io) {
  if (io->from) HFC_FORWARD_IF_ERROR(run_reorder(p, io->from, io->inner, io->user));
  return HFC_OK;
}

static int execute(hfc_nn_conv_plan *p, dnnl_primitive_t prim, int n, dnnl_exec_arg_t *args) {
  args[n].arg = DNNL_ARG_SCRATCHPAD;
  args[n].memory = p->scratch;
  dnnl_status_t st = dnnl_primitive_execute(prim, p->stream, n + 1, args);
  HFC_RETURN_ERROR_IF(st != dnnl_success, HFC_EINTERNAL,
                      "oneDNN: convolution execute failed (status %d)", (int)st);
  return HFC_OK;
}

static void dnnl_plan_free(hfc_nn_conv_plan *p) {
  if (!p) return;
  io_destroy(&p->f_src);
  io_destroy(&p->f_wei);
  io_destroy(&p->f_dst);
  io_destroy(&p->d_diff_dst);
  io_destroy(&p->d_wei);
  io_destroy(&p->d_diff_src);
  io_destroy(&p->w_src);
  io_destroy(&p->w_diff_dst);
  io_destroy(&p->w_diff_wei);
  if (p->f_bias) dnnl_memory_destroy(p->f_bias);
  if (p->w_diff_bias) dnnl_memory_destroy(p->w_diff_bias);
  if (p->scratch) dnnl_memory_destroy(p->scratch);
  if (p->fwd) dnnl_primitive_destroy(p->fwd);
  if (p->bwd_data) dnnl_primitive_destroy(p->bwd_data);
  if (p->bwd_weights) dnnl_primitive_destroy(p->bwd_weights);
  if (p->stream) dnnl_stream_destroy(p->stream);
  free(p->scratch_buffer);
  free(p->zero_bias);
  free(p->spare_db);
  free(p);
}

static const dnnl_memory_desc_t *query(const_dnnl_primitive_desc_t pd, dnnl_query_t what) {
  return dnnl_primitive_desc_query_md(pd, what, 0);
}

static int dnnl_plan_create(const hfc_nn_conv2d_shape *shape, int n_threads,
                            hfc_nn_conv_plan **out) {
  *out = NULL;
  hfc_nn_conv2d_shape s = *shape;
  HFC_FORWARD_IF_ERROR(hfc_nn_conv2d_shape_check(&s));
  pthread_once(&g_engine_once, engine_init);
  HFC_RETURN_ERROR_IF(g_engine_status != dnnl_success, HFC_EUNSUPPORTED,
                      "oneDNN: no CPU engine (status %d)", (int)g_engine_status);
  int rc = HFC_OK;
  dnnl_primitive_attr_t attr = NULL;
  dnnl_primitive_desc_t pd_f = NULL, pd_d = NULL, pd_w = NULL;
  hfc_nn_conv_plan *p = hfc_calloc_array(1, sizeof *p);
  if (!p) return HFC_ENOMEM;
  p->s = s;
  p->n_threads = n_threads;
  HFC_NEW_ZEROED(p->zero_bias, (size_t)s.c_out);
  HFC_NEW_ARRAY(p->spare_db, (size_t)s.c_out);
  if (!p->zero_bias || !p->spare_db) {
    rc = HFC_ENOMEM;
    goto fail;
  }
  DNNL_TRY(rc, dnnl_stream_create(&p->stream, g_engine, dnnl_stream_default_flags), fail);

  int g = s.groups;
  dnnl_dims_t src_dims = {s.n, s.c_in, s.h_in, s.w_in};
  dnnl_dims_t dst_dims = {s.n, s.c_out, s.h_out, s.w_out};
  dnnl_dims_t bias_dims = {s.c_out};
  dnnl_dims_t strides = {s.stride_h, s.stride_w};
  dnnl_dims_t dilates = {s.dil_h - 1, s.dil_w - 1}; /* oneDNN counts the gaps, 0 = dense */
  dnnl_dims_t pad = {s.pad_h, s.pad_w};
  /* The same padding on both sides: h_out = floor((h + 2p - span) / stride) + 1 holds for it,
   * which is what oneDNN checks. */
  dnnl_memory_desc_t src_u, dst_u, wei_u, bias_md, src_a, dst_a, wei_a;
  DNNL_TRY(rc, dnnl_memory_desc_init_by_tag(&src_u, 4, src_dims, dnnl_f32, dnnl_nchw), fail);
  DNNL_TRY(rc, dnnl_memory_desc_init_by_tag(&dst_u, 4, dst_dims, dnnl_f32, dnnl_nchw), fail);
  DNNL_TRY(rc, dnnl_memory_desc_init_by_tag(&bias_md, 1, bias_dims, dnnl_f32, dnnl_x), fail);
  if (g == 1) {
    dnnl_dims_t wd = {s.c_out, s.c_in, s.k_h, s.k_w};
    DNNL_TRY(rc, dnnl_memory_desc_init_by_tag(&wei_u, 4, wd, dnnl_f32, dnnl_oihw), fail);
    DNNL_TRY(rc, dnnl_memory_desc_init_by_tag(&wei_a, 4, wd, dnnl_f32, dnnl_format_tag_any), fail);
  } else {
    /* OIHW with O = g * (c_out / g) is byte-identical to GOIHW. */
    dnnl_dims_t wd = {g, s.c_out / g, s.c_in / g, s.k_h, s.k_w};
    DNNL_TRY(rc, dnnl_memory_desc_init_by_tag(&wei_u, 5, wd, dnnl_f32, dnnl_goihw), fail);
    DNNL_TRY(rc, dnnl_memory_desc_init_by_tag(&wei_a, 5, wd, dnnl_f32, dnnl_format_tag_any), fail);
  }
  DNNL_TRY(rc, dnnl_memory_desc_init_by_tag(&src_a, 4, src_dims, dnnl_f32, dnnl_format_tag_any),
           fail);
  DNNL_TRY(rc, dnnl_memory_desc_init_by_tag(&dst_a, 4, dst_dims, dnnl_f32, dnnl_format_tag_any),
           fail);

  DNNL_TRY(rc, dnnl_primitive_attr_create(&attr), fail);
  DNNL_TRY(rc, dnnl_primitive_attr_set_scratchpad_mode(attr, dnnl_scratchpad_mode_user), fail);

  dnnl_convolution_desc_t cd_f, cd_d, cd_w;
  DNNL_TRY(rc,
           dnnl_dilated_convolution_forward_desc_init(&cd_f, dnnl_forward_training,
                                                      dnnl_convolution_direct, &src_a, &wei_a,
                                                      &bias_md, &dst_a, strides, dilates, pad, pad),
           fail);
  DNNL_TRY(rc, dnnl_primitive_desc_create(&pd_f, &cd_f, attr, g_engine, NULL), fail);
  DNNL_TRY(rc,
           dnnl_dilated_convolution_backward_data_desc_init(&cd_d, dnnl_convolution_direct, &src_a,
                                                            &wei_a, &dst_a, strides, dilates, pad,
                                                            pad),
           fail);
  DNNL_TRY(rc, dnnl_primitive_desc_create(&pd_d, &cd_d, attr, g_engine, pd_f), fail);
  DNNL_TRY(rc,
           dnnl_dilated_convolution_backward_weights_desc_init(&cd_w, dnnl_convolution_direct,
                                                               &src_a, &wei_a, &bias_md, &dst_a,
                                                               strides, dilates, pad, pad),
           fail);
  DNNL_TRY(rc, dnnl_primitive_desc_create(&pd_w, &cd_w, attr, g_engine, pd_f), fail);

  DNNL_TRY(rc, dnnl_primitive_create(&p->fwd, pd_f), fail);
  DNNL_TRY(rc, dnnl_primitive_create(&p->bwd_data, pd_d), fail);
  DNNL_TRY(rc, dnnl_primitive_create(&p->bwd_weights, pd_w), fail);

  HFC_CHECK_GOTO(rc, io_create(&p->f_src, &src_u, query(pd_f, dnnl_query_src_md), 1, 0), fail);
  HFC_CHECK_GOTO(rc, io_create(&p->f_wei, &wei_u, query(pd_f, dnnl_query_weights_md), 1, 0), fail);
  HFC_CHECK_GOTO(rc, io_create(&p->f_dst, &dst_u, query(pd_f, dnnl_query_dst_md), 0, 1), fail);
  HFC_CHECK_GOTO(rc, io_create(&p->d_diff_dst, &dst_u, query(pd_d, dnnl_query_diff_dst_md), 1, 0),
                 fail);
  HFC_CHECK_GOTO(rc, io_create(&p->d_wei, &wei_u, query(pd_d, dnnl_query_weights_md), 1, 0), fail);
  HFC_CHECK_GOTO(rc, io_create(&p->d_diff_src, &src_u, query(pd_d, dnnl_query_diff_src_md), 0, 1),
                 fail);
  HFC_CHECK_GOTO(rc, io_create(&p->w_src, &src_u, query(pd_w, dnnl_query_src_md), 1, 0), fail);
  HFC_CHECK_GOTO(rc, io_create(&p->w_diff_dst, &dst_u, query(pd_w, dnnl_query_diff_dst_md), 1, 0),
                 fail);
  HFC_CHECK_GOTO(rc,
                 io_create(&p->w_diff_wei, &wei_u, query(pd_w, dnnl_query_diff_weights_md), 0, 1),
                 fail);
  DNNL_TRY(rc, dnnl_memory_create(&p->f_bias, &bias_md, g_engine, DNNL_MEMORY_NONE), fail);
  DNNL_TRY(rc, dnnl_memory_create(&p->w_diff_bias, &bias_md, g_engine, DNNL_MEMORY_NONE), fail);

  /* One scratchpad, as large as the largest of the three primitives needs. */
  const dnnl_memory_desc_t *sp[3] = {query(pd_f, dnnl_query_scratchpad_md),
                                     query(pd_d, dnnl_query_scratchpad_md),
                                     query(pd_w, dnnl_query_scratchpad_md)};
  size_t best = 0;
  int best_k = 0;
  for (int k = 0; k < 3; k++) {
    size_t b = dnnl_memory_desc_get_size(sp[k]);
    if (b > best) best = b, best_k = k;
  }
  p->scratch_buffer = hfc_malloc_array(best ? best : 1, 1);
  if (!p->scratch_buffer) {
    rc = HFC_ENOMEM;
    goto fail;
  }
  DNNL_TRY(rc, dnnl_memory_create(&p->scratch, sp[best_k], g_engine, p->scratch_buffer), fail);
  *out = p;
  p = NULL;
fail:
  if (attr) dnnl_primitive_attr_destroy(attr);
  if (pd_f) dnnl_primitive_desc_destroy(pd_f);
  if (pd_d) dnnl_primitive_desc_destroy(pd_d);
  if (pd_w) dnnl_primitive_desc_destroy(pd_w);
  dnnl_plan_free(p);
  return rc;
}

/* oneDNN's OpenMP runtime reads omp_get_max_threads() at each call; a plan made for n threads
 * runs with n. */
static int set_threads(const hfc_nn_conv_plan *p) {
  int prev = omp_get_max_threads();
  if (p->n_threads > 0) omp_set_num_threads(p->n_threads);
  return prev;
}

static int conv_forward(hfc_nn_conv_plan *p, const float *x, const float *w, const float *b,
                        float *y) {
  int prev = set_threads(p);
  int rc = HFC_OK;
  HFC_CHECK_GOTO(rc, io_in(p, &p->f_src, x), out);
  HFC_CHECK_GOTO(rc, io_in(p, &p->f_wei, w), out);
  HFC_CHECK_GOTO(rc, io_bind_out(&p->f_dst, y), out);
  dnnl_memory_set_data_handle(p->f_bias, b ? (void *)b : (void *)p->zero_bias);
  dnnl_exec_arg_t args[5] = {{DNNL_ARG_SRC, p->f_src.inner},
                             {DNNL_ARG_WEIGHTS, p->f_wei.inner},
                             {DNNL_ARG_DST, p->f_dst.inner},
                             {DNNL_ARG_BIAS, p->f_bias}};
  HFC_CHECK_GOTO(rc, execute(p, p->fwd, 4, args), out);
  HFC_CHECK_GOTO(rc, io_out(p, &p->f_dst), out);
out:
  omp_set_num_threads(prev);
  return rc;
}

static int conv_backward_data(hfc_nn_conv_plan *p, const float *dy, const float *w, float *dx) {
  int prev = set_threads(p);
  int rc = HFC_OK;
  HFC_CHECK_GOTO(rc, io_in(p, &p->d_diff_dst, dy), out);
  HFC_CHECK_GOTO(rc, io_in(p, &p->d_wei, w), out);
  HFC_CHECK_GOTO(rc, io_bind_out(&p->d_diff_src, dx), out);
  dnnl_exec_arg_t args[4] = {{DNNL_ARG_DIFF_DST, p->d_diff_dst.inner},
                             {DNNL_ARG_WEIGHTS, p->d_wei.inner},
                             {DNNL_ARG_DIFF_SRC, p->d_diff_src.inner}};
  HFC_CHECK_GOTO(rc, execute(p, p->bwd_data, 3, args), out);
  HFC_CHECK_GOTO(rc, io_out(p, &p->d_diff_src), out);
out:
  omp_set_num_threads(prev);
  return rc;
}

static int conv_backward_weights(hfc_nn_conv_plan *p, const float *x, const float *dy, float *dw,
                                 float *db) {
  int prev = set_threads(p);
  int rc = HFC_OK;
  HFC_CHECK_GOTO(rc, io_in(p, &p->w_src, x), out);
  HFC_CHECK_GOTO(rc, io_in(p, &p->w_diff_dst, dy), out);
  HFC_CHECK_GOTO(rc, io_bind_out(&p->w_diff_wei, dw), out);
  dnnl_memory_set_data_handle(p->w_diff_bias, db ? db : p->spare_db);
  dnnl_exec_arg_t args[5] = {{DNNL_ARG_SRC, p->w_src.inner},
                             {DNNL_ARG_DIFF_DST, p->w_diff_dst.inner},
                             {DNNL_ARG_DIFF_WEIGHTS, p->w_diff_wei.inner},
                             {DNNL_ARG_DIFF_BIAS, p->w_diff_bias}};
  HFC_CHECK_GOTO(rc, execute(p, p->bwd_weights, 4, args), out);
  HFC_CHECK_GOTO(rc, io_out(p, &p->w_diff_wei), out);
out:
  omp_set_num_threads(prev);
  return rc;
}

const hfc_nn_conv_backend hfc_nn_conv_backend_dnnl = {
    "dnnl", dnnl_plan_create, dnnl_plan_free, conv_forward, conv_backward_data,
    conv_backward_weights};

#endif /* HFC_HAVE_DNNL */
