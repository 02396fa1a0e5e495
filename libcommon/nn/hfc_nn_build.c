/* ResNet and U-Net config generators (see hfc_nn_build.h for the architectures). */
#include "nn/hfc_nn_build.h"

#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/hfc_alloc.h"
#include "core/hfc_error.h"

typedef struct sbuf {
  char *s;
  size_t n, cap;
  int failed;
} sbuf;

static void __attribute__((format(printf, 2, 3))) put(sbuf *b, const char *fmt, ...) {
  if (b->failed) return;
  for (;;) {
    va_list ap;
    va_start(ap, fmt);
    int w = vsnprintf(b->s ? b->s + b->n : NULL, b->s ? b->cap - b->n : 0, fmt, ap);
    va_end(ap);
    if (w < 0) {
      b->failed = 1;
      return;
    }
    if (b->s && (size_t)w < b->cap - b->n) {
      b->n += (size_t)w;
      return;
    }
    size_t nc = b->cap ? b->cap : 4096;
    while (nc < b->n + (size_t)w + 1) nc *= 2;
    char *ns = hfc_realloc_array(b->s, nc, 1);
    if (!ns) {
      b->failed = 1;
      return;
    }
    b->s = ns;
    b->cap = nc;
  }
}

static int finish(sbuf *b, char **text) {
  if (b->failed) {
    free(b->s);
    return hfc_error_set(HFC_ENOMEM, "network config: out of memory");
  }
  *text = b->s;
  return HFC_OK;
}

hfc_nn_resnet_opts hfc_nn_resnet_defaults(int depth) {
  hfc_nn_resnet_opts o = {depth, 64, 3, 1000, 224, 224};
  return o;
}

hfc_nn_unet_opts hfc_nn_unet_defaults(void) {
  hfc_nn_unet_opts o = {4, 32, 3, 32, 256, 256, 0};
  return o;
}

int hfc_nn_resnet_config(const hfc_nn_resnet_opts *o, char **text) {
  *text = NULL;
  static const int blocks18[4] = {2, 2, 2, 2}, blocks34[4] = {3, 4, 6, 3};
  const int *blocks;
  int bottleneck = 0;
  if (o->depth == 18) {
    blocks = blocks18;
  } else if (o->depth == 34 || o->depth == 50) {
    blocks = blocks34;
    bottleneck = o->depth == 50;
  } else {
    return hfc_error_set(HFC_EINVAL, "resnet: depth %d (18, 34 or 50)", o->depth);
  }
  HFC_RETURN_ERROR_IF(o->width < 1 || o->width > 4096, HFC_EINVAL, "resnet: width %d", o->width);
  HFC_RETURN_ERROR_IF(o->in_channels < 1, HFC_EINVAL, "resnet: in_channels %d", o->in_channels);
  HFC_RETURN_ERROR_IF(o->n_outputs < 0, HFC_EINVAL, "resnet: n_outputs %d", o->n_outputs);
  /* Stem /4, then three stride-2 stages: every map stays >= 1 pixel for inputs >= 32. */
  HFC_RETURN_ERROR_IF(o->input_h < 32 || o->input_w < 32, HFC_EINVAL,
                      "resnet: input %dx%d is smaller than 32x32", o->input_h, o->input_w);
  int exp = bottleneck ? 4 : 1;
  sbuf b = {0};
  put(&b, "# ResNet-%d, width %d (torchvision layout and names)\n", o->depth, o->width);
  put(&b, "input c=%d h=%d w=%d\n", o->in_channels, o->input_h, o->input_w);
  put(&b, "conv name=conv1 out=%d k=7 s=2 p=3 bias=0\nbn name=bn1\nrelu name=relu\n", o->width);
  put(&b, "maxpool name=maxpool k=3 s=2 p=1\n");
  const char *x = "maxpool";
  char prev[64];
  int inplanes = o->width;
  for (int stage = 0; stage < 4; stage++) {
    int planes = o->width << stage;
    for (int k = 0; k < blocks[stage]; k++) {
      int stride = (stage > 0 && k == 0) ? 2 : 1;
      char p[48];
      snprintf(p, sizeof p, "layer%d.%d", stage + 1, k);
      if (bottleneck) {
        put(&b, "conv name=%s.conv1 in=%s out=%d k=1 bias=0\nbn name=%s.bn1\nrelu name=%s.relu1\n",
            p, x, planes, p, p);
        put(&b,
            "conv name=%s.conv2 out=%d k=3 s=%d p=1 bias=0\nbn name=%s.bn2\nrelu name=%s.relu2\n",
            p, planes, stride, p, p);
        put(&b, "conv name=%s.conv3 out=%d k=1 bias=0\nbn name=%s.bn3\n", p, planes * exp, p);
      } else {
        put(&b, "conv name=%s.conv1 in=%s out=%d k=3 s=%d p=1 bias=0\nbn name=%s.bn1\n", p, x,
            planes, stride, p);
        put(&b, "relu name=%s.relu1\nconv name=%s.conv2 out=%d k=3 p=1 bias=0\nbn name=%s.bn2\n", p,
            p, planes, p);
      }
      const char *last = bottleneck ? "bn3" : "bn2";
      if (stride != 1 || inplanes != planes * exp) {
        put(&b, "conv name=%s.downsample.0 in=%s out=%d k=1 s=%d bias=0\n", p, x, planes * exp,
            stride);
        put(&b, "bn name=%s.downsample.1\n", p);
        put(&b, "add name=%s.add %s.%s %s.downsample.1\n", p, p, last, p);
      } else {
        put(&b, "add name=%s.add %s.%s %s\n", p, p, last, x);
      }
      put(&b, "relu name=%s\n", p);
      snprintf(prev, sizeof prev, "%s", p);
      x = prev;
      inplanes = planes * exp;
    }
  }
  put(&b, "gap name=avgpool\nflatten name=flatten\n");
  if (o->n_outputs > 0) put(&b, "linear name=fc out=%d\n", o->n_outputs);
  return finish(&b, text);
}

static void unet_block(sbuf *b, const char *p, const char *in, int ch, int gn) {
  for (int i = 1; i <= 2; i++) {
    put(b, "conv name=%s.conv%d", p, i);
    if (i == 1) put(b, " in=%s", in);
    put(b, " out=%d k=3 p=1 bias=0\n", ch);
    if (gn)
      put(b, "gn name=%s.gn%d groups=%d\n", p, i, gn);
    else
      put(b, "bn name=%s.bn%d\n", p, i);
    if (i == 1)
      put(b, "relu name=%s.relu1\n", p);
    else
      put(b, "relu name=%s\n", p);
  }
}

int hfc_nn_unet_config(const hfc_nn_unet_opts *o, char **text) {
  *text = NULL;
  HFC_RETURN_ERROR_IF(o->depth < 1 || o->depth > 8, HFC_EINVAL, "unet: depth %d (1..8)", o->depth);
  HFC_RETURN_ERROR_IF(o->base < 1 || o->base > 4096, HFC_EINVAL, "unet: base %d", o->base);
  HFC_RETURN_ERROR_IF(o->in_channels < 1 || o->out_channels < 1, HFC_EINVAL,
                      "unet: in_channels %d, out_channels %d", o->in_channels, o->out_channels);
  int m = 1 << o->depth;
  HFC_RETURN_ERROR_IF(o->input_h < m || o->input_w < m || o->input_h % m || o->input_w % m,
                      HFC_EINVAL, "unet: input %dx%d is not a multiple of 2^depth = %d", o->input_h,
                      o->input_w, m);
  HFC_RETURN_ERROR_IF(o->group_norm < 0 || (o->group_norm > 0 && o->base % o->group_norm),
                      HFC_EINVAL, "unet: base %d is not divisible by group_norm %d", o->base,
                      o->group_norm);
  sbuf b = {0};
  put(&b, "# U-Net, depth %d, base %d channels (METHOD.md section 3)\n", o->depth, o->base);
  put(&b, "input c=%d h=%d w=%d\n", o->in_channels, o->input_h, o->input_w);
  char p[32], in[32];
  unet_block(&b, "enc0", "input", o->base, o->group_norm);
  for (int l = 1; l <= o->depth; l++) {
    put(&b, "maxpool name=pool%d in=enc%d k=2\n", l, l - 1);
    snprintf(p, sizeof p, "enc%d", l);
    snprintf(in, sizeof in, "pool%d", l);
    unet_block(&b, p, in, o->base << l, o->group_norm);
  }
  for (int l = o->depth - 1; l >= 0; l--) {
    if (l == o->depth - 1)
      put(&b, "upsample name=up%d in=enc%d mode=bilinear scale=2\n", l, l + 1);
    else
      put(&b, "upsample name=up%d in=dec%d mode=bilinear scale=2\n", l, l + 1);
    put(&b, "concat name=cat%d up%d enc%d\n", l, l, l);
    snprintf(p, sizeof p, "dec%d", l);
    snprintf(in, sizeof in, "cat%d", l);
    unet_block(&b, p, in, o->base << l, o->group_norm);
  }
  put(&b, "conv name=head in=dec0 out=%d k=1\n", o->out_channels);
  return finish(&b, text);
}

static int build(int rc, char *text, const char *what, hfc_nn_net **out) {
  if (rc < 0) return rc;
  rc = hfc_nn_net_parse(text, what, out);
  free(text);
  return rc;
}

int hfc_nn_resnet_build(const hfc_nn_resnet_opts *o, hfc_nn_net **out) {
  char *text = NULL;
  *out = NULL;
  int rc = hfc_nn_resnet_config(o, &text);
  return build(rc, text, "resnet", out);
}

int hfc_nn_unet_build(const hfc_nn_unet_opts *o, hfc_nn_net **out) {
  char *text = NULL;
  *out = NULL;
  int rc = hfc_nn_unet_config(o, &text);
  return build(rc, text, "unet", out);
}
