/* Losses with reduction "mean" (PyTorch's default): L = (1/n) sum_i l(pred_i - target_i).
 *   mse:   l(d) = d^2
 *   l1:    l(d) = |d|            (gradient sign(d), 0 at d = 0, as PyTorch)
 *   huber: l(d) = d^2/2 for |d| <= delta, delta (|d| - delta/2) beyond (torch.nn.HuberLoss)
 * Each writes the loss to *loss (summed in double, in index order) and, when dpred is not NULL,
 * OVERWRITES dpred with scale * dL/dpred (pass scale = 1 normally; it lets a caller weight
 * several losses without another pass). pred, target, dpred hold n floats; n >= 1. */
#ifndef HFC_NN_LOSS_H
#define HFC_NN_LOSS_H

#include <stddef.h>

int hfc_nn_loss_mse(const float *pred, const float *target, size_t n, float scale, float *loss,
                    float *dpred);
int hfc_nn_loss_l1(const float *pred, const float *target, size_t n, float scale, float *loss,
                   float *dpred);
int hfc_nn_loss_huber(const float *pred, const float *target, size_t n, float delta, float scale,
                      float *loss, float *dpred);

#endif
