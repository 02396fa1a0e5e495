/* Unit tests of nn/hfc_nn_ckpt: file layout, resume bit-identical to an uninterrupted run
 * (linear regression with Adam, SGD momentum and a schedule), and refused mismatches. */
#include "hfc_test.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "core/hfc_error.h"
#include "io/hfc_safetensors.h"
#include "nn/hfc_nn_ckpt.h"
#include "nn/hfc_nn_init.h"
#include "nn/hfc_nn_net.h"
#include "nn/hfc_nn_optim.h"

enum { IN = 5, OUT = 3, BATCH = 16 };

typedef struct {
  float w[OUT * IN], b[OUT], gw[OUT * IN], gb[OUT];
  hfc_nn_optim_param prm[2];
  hfc_nn_optim *opt;
} model;

static void model_init(model *m, hfc_nn_optim_kind kind) {
  memset(m, 0, sizeof *m);
  HFC_ASSERT_OK(hfc_nn_init_kaiming_uniform(m->w, (int64_t[]){OUT, IN}, 2, sqrt(5.0), 0,
                                            HFC_NN_GAIN_LEAKY_RELU, 11, hfc_nn_stream_of("fc.weight")));
  m->prm[0] = hfc_nn_optim_param_make("fc.weight", m->w, m->gw, OUT * IN);
  m->prm[0].n_dims = 2;
  m->prm[0].shape[0] = OUT;
  m->prm[0].shape[1] = IN;
  m->prm[1] = hfc_nn_optim_param_make("fc.bias", m->b, m->gb, OUT);
  m->prm[1].weight_decay = 0;
  hfc_nn_optim_opts o = hfc_nn_optim_defaults(kind);
  o.lr = 0.05;
  o.momentum = 0.9;
  o.weight_decay = 1e-3;
  HFC_ASSERT_OK(hfc_nn_optim_create(&o, m->prm, 2, &m->opt));
}

/* One step on batch number t of a fixed synthetic data set; returns the loss. */
static double train_step(model *m, const hfc_nn_lr_schedule *sch) {
  int64_t t = hfc_nn_optim_step_count(m->opt);
  hfc_nn_rng r;
  hfc_nn_rng_seed(&r, 99, (uint64_t)t);
  memset(m->gw, 0, sizeof m->gw);
  memset(m->gb, 0, sizeof m->gb);
  double loss = 0;
  for (int s = 0; s < BATCH; s++) {
    float x[IN], y[OUT];
    for (int i = 0; i < IN; i++) x[i] = (float)(hfc_nn_rng_uniform(&r) * 2 - 1);
    for (int o = 0; o < OUT; o++) {
      double target = 0.3 * o - 0.5;
      for (int i = 0; i < IN; i++) target += (double)(i + 1) * (o - 1) * 0.2 * x[i];
      float pred = m->b[o];
      for (int i = 0; i < IN; i++) pred += m->w[o * IN + i] * x[i];
      y[o] = pred - (float)target;
      loss += 0.5 * y[o] * y[o] / BATCH;
    }
    for (int o = 0; o < OUT; o++) {
      m->gb[o] += y[o] / BATCH;
      for (int i = 0; i < IN; i++) m->gw[o * IN + i] += y[o] * x[i] / BATCH;
    }
  }
  HFC_ASSERT_OK(hfc_nn_optim_step(m->opt, hfc_nn_lr_at(sch, t)));
  return loss;
}

static void resume_case(hfc_nn_optim_kind kind) {
  hfc_nn_lr_schedule sch = {HFC_NN_LR_COSINE, 0.05, 0, 0, 60, 0.001, 5, 0.2};
  model a, b;
  model_init(&a, kind);
  double first = 0, last = 0;
  for (int s = 0; s < 60; s++) {
    last = train_step(&a, &sch);
    if (s == 0) first = last;
  }
  /* The same run, stopped after 25 steps, saved, and resumed in a fresh process-like state. */
  model_init(&b, kind);
  for (int s = 0; s < 25; s++) train_step(&b, &sch);
  const char *path = hfc_test_path("ckpt.safetensors");
  hfc_st_meta extra = {"run", "test"};
  HFC_ASSERT_OK(hfc_nn_ckpt_save(path, b.prm, 2, b.opt, &extra, 1));
  hfc_nn_optim_free(b.opt);
  model c;
  model_init(&c, kind);
  hfc_nn_optim_opts wrong = *hfc_nn_optim_get_opts(c.opt);
  wrong.lr = 123; /* the checkpoint's hyper-parameters replace these */
  HFC_ASSERT_OK(hfc_nn_optim_set_opts(c.opt, &wrong));
  hfc_safetensors_file *f;
  HFC_ASSERT_OK(hfc_nn_ckpt_load(path, c.prm, 2, c.opt, &f));
  assert_string_equal(hfc_safetensors_meta_get(f, "run"), "test");
  assert_string_equal(hfc_safetensors_meta_get(f, "hfc.step"), "25");
  assert_string_equal(hfc_safetensors_meta_get(f, "format"), "pt");
  assert_string_equal(hfc_safetensors_meta_get(f, "hfc.optimizer"), hfc_nn_optim_kind_name(kind));
  const hfc_st_entry *e = hfc_safetensors_find(f, "fc.weight");
  assert_non_null(e);
  assert_int_equal(e->n_dims, 2);
  assert_int_equal(e->shape[0], OUT);
  assert_int_equal(e->shape[1], IN);
  assert_int_equal(hfc_safetensors_count(f), 2 + hfc_nn_optim_state_count(c.opt));
  if (kind == HFC_NN_ADAM) assert_non_null(hfc_safetensors_find(f, "optimizer.fc.bias.exp_avg_sq"));
  if (kind == HFC_NN_SGD) assert_non_null(hfc_safetensors_find(f, "optimizer.fc.weight.momentum_buffer"));
  hfc_safetensors_free(f);
  HFC_ASSERT_NEAR(hfc_nn_optim_get_opts(c.opt)->lr, 0.05, 0);
  assert_int_equal(hfc_nn_optim_step_count(c.opt), 25);
  for (int s = 25; s < 60; s++) train_step(&c, &sch);
  assert_memory_equal(a.w, c.w, sizeof a.w);
  assert_memory_equal(a.b, c.b, sizeof a.b);
  for (size_t i = 0; i < hfc_nn_optim_state_count(a.opt); i++) {
    float *da, *dc;
    size_t n;
    hfc_nn_optim_state_at(a.opt, i, NULL, &da, &n, NULL);
    hfc_nn_optim_state_at(c.opt, i, NULL, &dc, NULL, NULL);
    assert_memory_equal(da, dc, n * sizeof(float));
  }
  print_message("%s: loss %.4f -> %.6f in 60 steps; resumed run bit-identical\n",
                hfc_nn_optim_kind_name(kind), first, last);
  assert_true(last < 0.05 * first);
  hfc_nn_optim_free(a.opt);
  hfc_nn_optim_free(c.opt);
}

static void test_resume_adam(void **state) {
  (void)state;
  resume_case(HFC_NN_ADAM);
}
static void test_resume_sgd(void **state) {
  (void)state;
  resume_case(HFC_NN_SGD);
}

static void test_load_mismatch(void **state) {
  (void)state;
  model a;
  model_init(&a, HFC_NN_ADAMW);
  const char *path = hfc_test_path("ck2.safetensors");
  HFC_ASSERT_OK(hfc_nn_ckpt_save(path, a.prm, 2, a.opt, NULL, 0));
  model b;
  model_init(&b, HFC_NN_ADAM);
  HFC_ASSERT_FAILS_WITH(hfc_nn_ckpt_load(path, b.prm, 2, b.opt, NULL), "\"adamw\", not \"adam\"");
  float w0 = b.w[0];
  b.prm[0].shape[0] = IN;
  b.prm[0].shape[1] = OUT;
  HFC_ASSERT_FAILS_WITH(hfc_nn_ckpt_load(path, b.prm, 2, NULL, NULL), "model's shape");
  HFC_ASSERT_NEAR(b.w[0], w0, 0); /* untouched */
  b.prm[1].name = "fc.bias2";
  HFC_ASSERT_FAILS_WITH(hfc_nn_ckpt_load(path, b.prm + 1, 1, NULL, NULL), "no tensor \"fc.bias2\"");
  hfc_st_meta bad = {"hfc.step", "1"};
  HFC_ASSERT_FAILS_WITH(hfc_nn_ckpt_save(path, a.prm, 2, a.opt, &bad, 1), "reserved");
  /* Weights-only checkpoints load without an optimiser. */
  HFC_ASSERT_OK(hfc_nn_ckpt_save(path, a.prm, 2, NULL, NULL, 0));
  HFC_ASSERT_OK(hfc_nn_ckpt_load(path, a.prm, 2, NULL, NULL));
  HFC_ASSERT_FAILS_WITH(hfc_nn_ckpt_load(path, a.prm, 2, a.opt, NULL), "no optimiser state");
  hfc_nn_optim_free(a.opt);
  hfc_nn_optim_free(b.opt);
}

/* A small conv net with batch norm (running statistics and the int64 num_batches_tracked). */
static const char *k_net_cfg =
    "input c=2 h=4 w=4\n"
    "conv name=conv1 out=3 k=3 p=1\n"
    "bn name=bn1\n"
    "relu\n"
    "linear name=fc out=2\n";

static void net_step(hfc_nn_net *net, hfc_nn_optim *opt, int t) {
  float x[2 * 2 * 4 * 4];
  hfc_nn_fill_normal(x, sizeof x / sizeof x[0], 0, 1, 5, (uint64_t)t);
  hfc_nn_tensor xt;
  HFC_ASSERT_OK(hfc_nn_tensor_view(&xt, x, 4, (int[]){2, 2, 4, 4}));
  const hfc_nn_tensor *y;
  HFC_ASSERT_OK(hfc_nn_net_forward(net, &xt, 1, &y));
  float dy[4];
  for (int i = 0; i < 4; i++) dy[i] = y->data[i] - (float)i; /* MSE towards 0, 1, 2, 3 */
  hfc_nn_net_zero_grad(net);
  HFC_ASSERT_OK(hfc_nn_net_backward(net, dy));
  HFC_ASSERT_OK(hfc_nn_optim_step(opt, 0.01));
}

static void make_net(hfc_nn_net **net, hfc_nn_optim **opt) {
  HFC_ASSERT_OK(hfc_nn_net_parse(k_net_cfg, "test.cfg", net));
  hfc_nn_net_init_default(*net, 3);
  hfc_nn_optim_param *prm;
  size_t n;
  HFC_ASSERT_OK(hfc_nn_optim_params_from_net(*net, &prm, &n));
  assert_int_equal(n, 6); /* conv w, b; bn w, b; fc w, b */
  assert_string_equal(prm[0].name, "conv1.weight");
  assert_int_equal(prm[0].n_dims, 4);
  hfc_nn_optim_opts o = hfc_nn_optim_defaults(HFC_NN_ADAMW);
  HFC_ASSERT_OK(hfc_nn_optim_create(&o, prm, n, opt));
  free(prm);
}

static void test_net_checkpoint(void **state) {
  (void)state;
  hfc_nn_net *a, *b;
  hfc_nn_optim *oa, *ob;
  make_net(&a, &oa);
  for (int t = 0; t < 3; t++) net_step(a, oa, t);
  const char *path = hfc_test_path("net.safetensors");
  HFC_ASSERT_OK(hfc_nn_ckpt_save_net(path, a, oa, NULL, 0));
  make_net(&b, &ob);
  hfc_safetensors_file *f;
  HFC_ASSERT_OK(hfc_nn_ckpt_load_net(path, b, ob, &f));
  const hfc_st_entry *nbt = hfc_safetensors_find(f, "bn1.num_batches_tracked");
  assert_non_null(nbt);
  assert_int_equal(nbt->dtype, HFC_ST_I64);
  assert_int_equal(nbt->n_dims, 0);
  assert_non_null(hfc_safetensors_find(f, "bn1.running_var"));
  assert_non_null(hfc_safetensors_find(f, "optimizer.fc.weight.exp_avg_sq"));
  hfc_safetensors_free(f);
  /* Both continue identically; every parameter and buffer matches bit for bit. */
  for (int t = 3; t < 5; t++) {
    net_step(a, oa, t);
    net_step(b, ob, t);
  }
  assert_int_equal(hfc_nn_net_n_params(a), hfc_nn_net_n_params(b));
  for (int i = 0; i < hfc_nn_net_n_params(a); i++) {
    hfc_nn_param *pa = hfc_nn_net_param(a, i), *pb = hfc_nn_net_param(b, i);
    assert_string_equal(pa->name, pb->name);
    if (pa->value) assert_memory_equal(pa->value, pb->value, pa->numel * sizeof(float));
    if (pa->value_i64) assert_memory_equal(pa->value_i64, pb->value_i64, pa->numel * sizeof(int64_t));
  }
  assert_int_equal(*hfc_nn_net_find_param(b, "bn1.num_batches_tracked")->value_i64, 5);
  hfc_nn_optim_free(oa);
  hfc_nn_optim_free(ob);
  hfc_nn_net_free(a);
  hfc_nn_net_free(b);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_resume_adam),
      cmocka_unit_test(test_resume_sgd),
      cmocka_unit_test(test_load_mismatch),
      cmocka_unit_test(test_net_checkpoint),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
