/* libFuzzer target for the network config parser (hfc_nn_net_parse). Only the parse is run
 * (parameters are allocated, zero; no forward pass). To keep each run small the wrapper rejects
 * configs over 4 KiB and an input line declaring more than 64x64 pixels, 64 channels or 4096
 * features; the library itself caps one layer's parameter tensor (HFC_NN_MAX_PARAM_NUMEL).
 * Every accepted network must have layers, a non-empty output shape and parameters whose numel
 * is the product of their shape, whose names are unique and findable, and whose memory exists. */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "nn/hfc_nn_net.h"

#define MAX_TEXT 4096

/* 1 when the first "input" line's sizes are within the fuzz limits (or absent/unparsable: the
 * parser then rejects the text without allocating anything sized from it). */
static int input_small(const char *t) {
  const char *p = strstr(t, "input");
  while (p) {
    const char *eol = strchr(p, '\n');
    size_t len = eol ? (size_t)(eol - p) : strlen(p);
    for (const char *q = p; q < p + len; q++) {
      if ((*q == 'c' || *q == 'h' || *q == 'w' || *q == 'f') && q + 1 < p + len && q[1] == '=') {
        long v = strtol(q + 2, NULL, 10);
        if (v > (*q == 'f' ? 4096 : 64)) return 0;
      }
    }
    p = strstr(p + 5, "input");
  }
  return 1;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);
int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
  if (size > MAX_TEXT) return 0;
  char text[MAX_TEXT + 1];
  memcpy(text, data, size);
  text[size] = '\0';
  if (!input_small(text)) return 0;
  hfc_nn_net *net;
  if (hfc_nn_net_parse(text, "fuzz.cfg", &net) < 0) return 0;
  if (hfc_nn_net_n_layers(net) < 1) abort();
  const hfc_nn_tensor *o = hfc_nn_net_output_shape(net);
  if (!o || o->ndim < 1 || o->numel == 0) abort();
  for (int i = 0; i < hfc_nn_net_n_params(net); i++) {
    hfc_nn_param *p = hfc_nn_net_param(net, i);
    size_t n = 1;
    for (int d = 0; d < p->ndim; d++) n *= (size_t)p->shape[d];
    if (n != p->numel || (!p->value && !p->value_i64)) abort();
    if (p->trainable && !p->grad) abort();
    if (hfc_nn_net_find_param(net, p->name) != p) abort();
    /* the memory must be as large as numel says (ASan checks the last element) */
    if (p->value && p->numel) p->value[p->numel - 1] = 1.0f;
  }
  hfc_nn_net_free(net);
  return 0;
}
