/* TEMPORARY (lead, wip-dnnl): shape check and backend lookup until the nn core lands. */
#include "nn/hfc_nn_conv.h"

#include <string.h>

#include "core/hfc_error.h"

#ifdef HFC_HAVE_DNNL
extern const hfc_nn_conv_backend hfc_nn_conv_backend_dnnl;
#endif

int hfc_nn_conv2d_shape_check(hfc_nn_conv2d_shape *s) {
  HFC_RETURN_ERROR_IF(s->n < 1 || s->c_in < 1 || s->h_in < 1 || s->w_in < 1 || s->c_out < 1 ||
                          s->k_h < 1 || s->k_w < 1 || s->stride_h < 1 || s->stride_w < 1 ||
                          s->pad_h < 0 || s->pad_w < 0 || s->dil_h < 1 || s->dil_w < 1 ||
                          s->groups < 1,
                      HFC_EINVAL, "conv2d: sizes must be positive");
  HFC_RETURN_ERROR_IF(s->c_in % s->groups || s->c_out % s->groups, HFC_EINVAL,
                      "conv2d: channels not divisible by groups");
  int eh = s->h_in + 2 * s->pad_h - s->dil_h * (s->k_h - 1) - 1;
  int ew = s->w_in + 2 * s->pad_w - s->dil_w * (s->k_w - 1) - 1;
  HFC_RETURN_ERROR_IF(eh < 0 || ew < 0, HFC_EINVAL, "conv2d: empty output");
  s->h_out = eh / s->stride_h + 1;
  s->w_out = ew / s->stride_w + 1;
  return HFC_OK;
}

const hfc_nn_conv_backend *hfc_nn_conv_backend_default(void) {
#ifdef HFC_HAVE_DNNL
  return &hfc_nn_conv_backend_dnnl;
#else
  return NULL;
#endif
}

const hfc_nn_conv_backend *hfc_nn_conv_backend_find(const char *name) {
#ifdef HFC_HAVE_DNNL
  if (strcmp(name, "dnnl") == 0) return &hfc_nn_conv_backend_dnnl;
#endif
  return NULL;
}
