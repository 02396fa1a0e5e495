/* Unit tests of nn/hfc_nn_net and nn/hfc_nn_build: config parsing and its error messages, the
 * ResNet/U-Net builders (torchvision parameter names and counts, shapes), gradient accumulation,
 * no allocation after the first training step, bit-identical repeated runs. */
#include "hfc_test.h"

#include <math.h>
#include <omp.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/hfc_error.h"
#include "nn/hfc_nn_build.h"
#include "nn/hfc_nn_loss.h"
#include "nn/hfc_nn_net.h"

static size_t n_trainable(hfc_nn_net *net) {
  size_t n = 0;
  for (int i = 0; i < hfc_nn_net_n_params(net); i++)
    if (hfc_nn_net_param(net, i)->trainable) n += hfc_nn_net_param(net, i)->numel;
  return n;
}

static void test_resnet_names(void **state) {
  (void)state;
  hfc_nn_resnet_opts o = hfc_nn_resnet_defaults(18);
  hfc_nn_net *net = NULL;
  HFC_ASSERT_OK(hfc_nn_resnet_build(&o, &net));
  /* torchvision.models.resnet18().state_dict(): 122 entries, 11689512 trainable values. */
  assert_int_equal(hfc_nn_net_n_params(net), 122);
  assert_int_equal((long)n_trainable(net), 11689512L);
  static const char *first[] = {
      "conv1.weight",          "bn1.weight",         "bn1.bias",
      "bn1.running_mean",      "bn1.running_var",    "bn1.num_batches_tracked",
      "layer1.0.conv1.weight", "layer1.0.bn1.weight"};
  for (int i = 0; i < 8; i++) assert_string_equal(hfc_nn_net_param(net, i)->name, first[i]);
  assert_string_equal(hfc_nn_net_param(net, 120)->name, "fc.weight");
  assert_string_equal(hfc_nn_net_param(net, 121)->name, "fc.bias");
  hfc_nn_param *p = hfc_nn_net_find_param(net, "layer2.0.downsample.0.weight");
  assert_non_null(p);
  assert_int_equal(p->ndim, 4);
  assert_int_equal(p->shape[0], 128);
  assert_int_equal(p->shape[1], 64);
  assert_int_equal(p->shape[2], 1);
  assert_non_null(hfc_nn_net_find_param(net, "layer4.1.bn2.running_var"));
  assert_false(hfc_nn_net_find_param(net, "layer4.1.bn2.running_var")->trainable);
  assert_null(hfc_nn_net_find_param(net, "layer1.0.downsample.0.weight"));
  assert_int_equal(hfc_nn_net_find_param(net, "fc.weight")->shape[1], 512);
  assert_int_equal(hfc_nn_net_output_shape(net)->shape[1], 1000);
  hfc_nn_net_free(net);

  o = hfc_nn_resnet_defaults(34);
  HFC_ASSERT_OK(hfc_nn_resnet_build(&o, &net));
  assert_int_equal((long)n_trainable(net), 21797672L); /* torchvision resnet34 */
  hfc_nn_net_free(net);
  o = hfc_nn_resnet_defaults(50);
  HFC_ASSERT_OK(hfc_nn_resnet_build(&o, &net));
  assert_int_equal((long)n_trainable(net), 25557032L); /* torchvision resnet50 */
  assert_int_equal(hfc_nn_net_n_params(net), 320);
  assert_non_null(hfc_nn_net_find_param(net, "layer3.5.conv3.weight"));
  assert_int_equal(hfc_nn_net_find_param(net, "fc.weight")->shape[1], 2048);
  hfc_nn_net_free(net);

  o.depth = 19;
  HFC_ASSERT_FAILS_WITH(hfc_nn_resnet_build(&o, &net), "resnet: depth 19");
}

static void test_unet_shapes(void **state) {
  (void)state;
  hfc_nn_unet_opts u = hfc_nn_unet_defaults();
  hfc_nn_net *net = NULL;
  HFC_ASSERT_OK(hfc_nn_unet_build(&u, &net));
  const hfc_nn_tensor *s = hfc_nn_net_output_shape(net);
  assert_int_equal(s->ndim, 4);
  assert_int_equal(s->shape[1], 32);
  assert_int_equal(s->shape[2], 256);
  assert_int_equal(s->shape[3], 256);
  assert_non_null(hfc_nn_net_find_param(net, "enc4.conv2.weight"));
  assert_int_equal(hfc_nn_net_find_param(net, "enc4.conv2.weight")->shape[0], 512);
  assert_int_equal(hfc_nn_net_find_param(net, "dec0.conv1.weight")->shape[1],
                   96); /* 64 upsampled + 32 skip */
  assert_int_equal(hfc_nn_net_find_param(net, "head.bias")->numel, 32);
  hfc_nn_net_free(net);

  u.depth = 2, u.base = 8, u.input_h = 16, u.input_w = 12, u.out_channels = 5, u.group_norm = 4;
  HFC_ASSERT_OK(hfc_nn_unet_build(&u, &net));
  hfc_nn_net_init_default(net, 3);
  int shape[4] = {2, 3, 16, 12};
  hfc_nn_tensor x;
  HFC_ASSERT_OK(hfc_nn_tensor_alloc(&x, 4, shape));
  for (size_t i = 0; i < x.numel; i++) x.data[i] = (float)sin(0.1 * (double)i);
  const hfc_nn_tensor *y;
  HFC_ASSERT_OK(hfc_nn_net_forward(net, &x, 1, &y));
  assert_int_equal(y->shape[0], 2);
  assert_int_equal(y->shape[1], 5);
  assert_int_equal(y->shape[2], 16);
  assert_int_equal(y->shape[3], 12);
  assert_non_null(hfc_nn_net_find_param(net, "enc1.gn2.weight"));
  hfc_nn_tensor_free(&x);
  hfc_nn_net_free(net);
  u.input_w = 10;
  HFC_ASSERT_FAILS_WITH(hfc_nn_unet_build(&u, &net), "not a multiple of 2^depth = 4");
}

typedef struct {
  const char *cfg, *needle;
} bad_case;

static void test_parser_errors(void **state) {
  (void)state;
  static const bad_case cases[] = {
      {"conv out=4", "cfg:1: the first line must be 'input"},
      {"input c=3 h=8\n", "cfg:1: input needs c= h= w="},
      {"input c=3 h=8 w=8\nconv out=4 k=3 zz=1", "cfg:2: conv: unknown option 'zz'"},
      {"input c=3 h=8 w=8\n\n# comment\nfoo", "cfg:4: unknown layer kind 'foo'"},
      {"input c=3 h=8 w=8\nconv out=x", "cfg:2: out=x is not an integer"},
      {"input c=3 h=8 w=8\nconv k=3", "cfg:2: conv needs out=<channels>"},
      {"input c=3 h=8 w=8\nrelu name=a\nrelu name=a", "cfg:3: name 'a' is already used"},
      {"input c=3 h=8 w=8\nadd a b", "cfg:2: input 'a' is not defined above"},
      {"input c=3 h=8 w=8\nconv out=4 k=9", "cfg:2: conv2d: h_in = 8"},
      {"input c=3 h=8 w=8\nconv out=4 g=2", "cfg:2: conv2d: c_in = 3 is not divisible"},
      {"input c=3 h=8 w=8\nconv name=a out=4 k=1\nadd a input",
       "cfg:3: add: input 1 has a different shape"},
      {"input c=3 h=8 w=8\nconv name=a out=4 k=3\nconcat a input",
       "cfg:3: concat: input 1 has size 8 in dimension 2"},
      {"input c=3 h=8 w=8\nmaxpool k=2 p=2", "cfg:2: maxpool: padding 2x2 exceeds half"},
      {"input c=3 h=8 w=8\nrelu\noutput nope", "cfg:3: output 'nope' is not a layer above"},
      {"input c=3 h=8 w=8\nconv out=4 k=3 k=5", "cfg:2: option 'k' given twice"},
      {"input c=3 h=8 w=8\nupsample mode=cubic", "cfg:2: upsample: mode=cubic"},
      {"input c=3 h=8 w=8\ngn groups=2", "cfg:2: gn: 3 channels are not divisible by groups=2"},
      {"input c=3 h=8 w=8\nrelu name=a/b", "cfg:2: name 'a/b' has a character"},
      {"input c=3 h=8 w=8\ninput c=1 h=1 w=1", "cfg:2: a second 'input' line"},
      {"input c=3 h=8 w=8\n", "cfg: no layers"},
      {"input c=3 h=8 w=8\nbn momentum=2", "cfg:2: bn: momentum=2 is not in [0, 1]"},
      {"input c=3 h=8 w=8\nconv out=4 backend=dnnx", "cfg:2: conv backend 'dnnx'"},
      /* sizes whose products overflow int or ask for terabytes (limits added with fuzz_nn_net) */
      {"input c=1 h=1 w=1\nconv out=1 k=1048576 p=1048576",
       "cfg:2: conv weight 1 x 1 x 1048576 x 1048576 exceeds the limit of 134217728 elements"},
      {"input c=1 h=1 w=1\nconv out=1 k=1048576 d=1048576",
       "smaller than the dilated kernel (1099510579201)"},
      {"input c=1024 h=1024 w=1024\nlinear out=1",
       "cfg:2: linear input of 1073741824 features exceeds the limit of 134217728"},
      {"input f=65536\nlinear out=4096", "cfg:2: linear weight 4096 x 65536 exceeds the limit"},
  };
  for (unsigned i = 0; i < sizeof cases / sizeof cases[0]; i++) {
    hfc_nn_net *net = (hfc_nn_net *)&net; /* must be reset to NULL on failure */
    HFC_ASSERT_FAILS_WITH(hfc_nn_net_parse(cases[i].cfg, "cfg", &net), cases[i].needle);
    assert_null(net);
  }
  hfc_nn_net *net = NULL;
  HFC_ASSERT_FAILS_WITH(hfc_nn_net_load("/nonexistent/net.cfg", &net), "/nonexistent/net.cfg");
}

static void test_config_file_roundtrip(void **state) {
  (void)state;
  hfc_nn_resnet_opts o = {18, 8, 1, 4, 32, 48};
  char *text = NULL;
  HFC_ASSERT_OK(hfc_nn_resnet_config(&o, &text));
  const char *path = hfc_test_path("resnet.cfg");
  hfc_test_write_file(path, text, strlen(text));
  hfc_nn_net *a = NULL, *b = NULL;
  HFC_ASSERT_OK(hfc_nn_net_load(path, &a));
  HFC_ASSERT_OK(hfc_nn_resnet_build(&o, &b));
  assert_int_equal(hfc_nn_net_n_params(a), hfc_nn_net_n_params(b));
  assert_int_equal(hfc_nn_net_n_layers(a), hfc_nn_net_n_layers(b));
  for (int i = 0; i < hfc_nn_net_n_params(a); i++)
    assert_string_equal(hfc_nn_net_param(a, i)->name, hfc_nn_net_param(b, i)->name);
  free(text);
  hfc_nn_net_free(a);
  hfc_nn_net_free(b);
}

/* One SGD step on a fixed batch: forward (train), MSE against a target, backward, update. */
static float train_step(hfc_nn_net *net, const hfc_nn_tensor *x, const float *target, float *dy) {
  const hfc_nn_tensor *y;
  HFC_ASSERT_OK(hfc_nn_net_forward(net, x, 1, &y));
  float loss;
  HFC_ASSERT_OK(hfc_nn_loss_mse(y->data, target, y->numel, 1.0f, &loss, dy));
  hfc_nn_net_zero_grad(net);
  HFC_ASSERT_OK(hfc_nn_net_backward(net, dy));
  for (int i = 0; i < hfc_nn_net_n_params(net); i++) {
    hfc_nn_param *p = hfc_nn_net_param(net, i);
    if (!p->trainable) continue;
    for (size_t k = 0; k < p->numel; k++) p->value[k] -= 0.05f * p->grad[k];
  }
  return loss;
}

typedef struct {
  hfc_nn_net *net;
  hfc_nn_tensor x;
  float *target, *dy;
} fixture;

static void fixture_make(fixture *f, int unet) {
  if (unet) {
    hfc_nn_unet_opts u = {2, 8, 3, 4, 16, 16, 0};
    HFC_ASSERT_OK(hfc_nn_unet_build(&u, &f->net));
  } else {
    hfc_nn_resnet_opts o = {18, 8, 3, 6, 32, 32};
    HFC_ASSERT_OK(hfc_nn_resnet_build(&o, &f->net));
  }
  hfc_nn_net_init_default(f->net, 42);
  int shape[4] = {2, 3, unet ? 16 : 32, unet ? 16 : 32};
  HFC_ASSERT_OK(hfc_nn_tensor_alloc(&f->x, 4, shape));
  hfc_test_rng r = {77};
  for (size_t i = 0; i < f->x.numel; i++) f->x.data[i] = (float)hfc_test_rng_uniform(&r);
  size_t ny = 2 * hfc_nn_net_output_shape(f->net)->numel;
  f->target = malloc(ny * sizeof(float));
  f->dy = malloc(ny * sizeof(float));
  for (size_t i = 0; i < ny; i++) f->target[i] = (float)(hfc_test_rng_uniform(&r) - 0.5);
}

static void fixture_free(fixture *f) {
  hfc_nn_net_free(f->net);
  hfc_nn_tensor_free(&f->x);
  free(f->target);
  free(f->dy);
}

static void test_no_alloc_after_first_step(void **state) {
  (void)state;
  for (int unet = 0; unet < 2; unet++) {
    fixture f;
    fixture_make(&f, unet);
    float l0 = train_step(f.net, &f.x, f.target, f.dy);
    unsigned long long n_alloc = hfc_nn_alloc_count();
    size_t hw = hfc_nn_arena_high_water(hfc_nn_net_arena(f.net));
    size_t res = hfc_nn_arena_reserved(hfc_nn_net_arena(f.net));
    float l = l0;
    for (int step = 2; step <= 5; step++) l = train_step(f.net, &f.x, f.target, f.dy);
    assert_int_equal(hfc_nn_alloc_count(), n_alloc);
    assert_int_equal(hfc_nn_arena_high_water(hfc_nn_net_arena(f.net)), hw);
    assert_int_equal(hfc_nn_arena_reserved(hfc_nn_net_arena(f.net)), res);
    print_message("%s: arena %.2f MB, loss %.4f -> %.4f after 5 SGD steps\n",
                  unet ? "unet" : "resnet", (double)hw / 1e6, (double)l0, (double)l);
    assert_true(l < l0); /* the steps descend on a fixed batch */
    fixture_free(&f);
  }
}

static void test_determinism(void **state) {
  (void)state;
  for (int unet = 0; unet < 2; unet++) {
    fixture a, b;
    fixture_make(&a, unet);
    fixture_make(&b, unet);
    for (int step = 0; step < 3; step++) {
      float la = train_step(a.net, &a.x, a.target, a.dy);
      float lb = train_step(b.net, &b.x, b.target, b.dy);
      assert_memory_equal(&la, &lb, sizeof la);
    }
    for (int i = 0; i < hfc_nn_net_n_params(a.net); i++) {
      hfc_nn_param *pa = hfc_nn_net_param(a.net, i), *pb = hfc_nn_net_param(b.net, i);
      if (pa->value) assert_memory_equal(pa->value, pb->value, pa->numel * sizeof(float));
      if (pa->grad) assert_memory_equal(pa->grad, pb->grad, pa->numel * sizeof(float));
    }
    fixture_free(&a);
    fixture_free(&b);
  }
}

static void test_grad_accumulates(void **state) {
  (void)state;
  fixture f;
  fixture_make(&f, 0);
  const hfc_nn_tensor *y;
  HFC_ASSERT_OK(hfc_nn_net_forward(f.net, &f.x, 1, &y));
  for (size_t i = 0; i < y->numel; i++) f.dy[i] = 1.0f;
  hfc_nn_net_zero_grad(f.net);
  HFC_ASSERT_OK(hfc_nn_net_backward(f.net, f.dy));
  hfc_nn_param *p = hfc_nn_net_find_param(f.net, "layer1.0.conv1.weight");
  size_t n = p->numel;
  float *g1 = malloc(n * sizeof *g1);
  memcpy(g1, p->grad, n * sizeof *g1);
  HFC_ASSERT_OK(hfc_nn_net_backward(f.net, f.dy));
  for (size_t i = 0; i < n; i++) HFC_ASSERT_NEAR(p->grad[i], 2.0f * g1[i], 1e-6 * fabs(g1[i]));
  hfc_nn_net_zero_grad(f.net);
  for (size_t i = 0; i < n; i++) HFC_ASSERT_NEAR(p->grad[i], 0.0, 0.0);
  /* Eval mode leaves the running statistics alone; a new batch size re-plans. */
  hfc_nn_param *rm = hfc_nn_net_find_param(f.net, "bn1.running_mean");
  float keep = rm->value[0];
  hfc_nn_tensor x1;
  int shape[4] = {1, 3, 32, 32};
  HFC_ASSERT_OK(hfc_nn_tensor_view(&x1, f.x.data, 4, shape));
  HFC_ASSERT_OK(hfc_nn_net_forward(f.net, &x1, 0, &y));
  assert_int_equal(y->shape[0], 1);
  assert_int_equal(y->shape[1], 6);
  HFC_ASSERT_NEAR(rm->value[0], keep, 0.0);
  free(g1);
  fixture_free(&f);
}

int main(void) {
  const struct CMUnitTest tests[] = {
      cmocka_unit_test(test_resnet_names),
      cmocka_unit_test(test_unet_shapes),
      cmocka_unit_test(test_parser_errors),
      cmocka_unit_test(test_config_file_roundtrip),
      cmocka_unit_test(test_no_alloc_after_first_step),
      cmocka_unit_test(test_determinism),
      cmocka_unit_test(test_grad_accumulates),
  };
  return cmocka_run_group_tests(tests, NULL, NULL);
}
