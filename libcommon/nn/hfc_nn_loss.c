/* MSE, L1 and Huber losses (mean reduction). The loss sum is serial in double: deterministic. */
#include "nn/hfc_nn_loss.h"

#include <math.h>

#include "core/hfc_error.h"

enum { L_MSE, L_L1, L_HUBER };

static int loss(int kind, const float *p, const float *t, size_t n, float delta, float scale,
                float *out, float *dp) {
  HFC_RETURN_ERROR_IF(n == 0, HFC_EINVAL, "loss: no elements");
  HFC_RETURN_ERROR_IF(kind == L_HUBER && !(delta > 0.0f), HFC_EINVAL,
                      "huber loss: delta = %g must be > 0", (double)delta);
  double acc = 0.0, inv = 1.0 / (double)n;
  float g = (float)(scale * inv);
  for (size_t i = 0; i < n; i++) {
    double d = (double)p[i] - (double)t[i];
    double ad = fabs(d);
    float gi;
    switch (kind) {
      case L_MSE:
        acc += d * d;
        gi = (float)(2.0 * d) * g;
        break;
      case L_L1:
        acc += ad;
        gi = d > 0 ? g : (d < 0 ? -g : 0.0f);
        break;
      default:
        if (ad <= delta) {
          acc += 0.5 * d * d;
          gi = (float)d * g;
        } else {
          acc += delta * (ad - 0.5 * delta);
          gi = d > 0 ? delta * g : -delta * g;
        }
        break;
    }
    if (dp) dp[i] = gi;
  }
  *out = (float)(acc * inv);
  return HFC_OK;
}

int hfc_nn_loss_mse(const float *pred, const float *target, size_t n, float scale, float *l,
                    float *dpred) {
  return loss(L_MSE, pred, target, n, 0.0f, scale, l, dpred);
}
int hfc_nn_loss_l1(const float *pred, const float *target, size_t n, float scale, float *l,
                   float *dpred) {
  return loss(L_L1, pred, target, n, 0.0f, scale, l, dpred);
}
int hfc_nn_loss_huber(const float *pred, const float *target, size_t n, float delta, float scale,
                      float *l, float *dpred) {
  return loss(L_HUBER, pred, target, n, delta, scale, l, dpred);
}
