/* Training checkpoints: one safetensors file (io/hfc_safetensors.h) that PyTorch reads as a
 * state dict.
 *
 *   tensors   "<param name>"                     F32, the parameter's shape ([n] when n_dims 0)
 *             "optimizer.<param name>.<buffer>"  F32, same shape (buffers: hfc_nn_optim.h)
 *   metadata  "format": "pt"
 *             "hfc.checkpoint": "1"
 *             "hfc.step": updates done, decimal
 *             "hfc.optimizer": "sgd" | "adam" | "adamw" | "adamax"
 *             "hfc.lr", "hfc.weight_decay", "hfc.momentum", "hfc.dampening", "hfc.nesterov",
 *             "hfc.beta1", "hfc.beta2", "hfc.eps": "%.17g" (round-trips doubles exactly)
 *             plus the caller's own pairs (keys must not start with "hfc." or be "format").
 *
 * Loading restores parameters, optimiser buffers, step and hyper-parameters bit-exactly, so a
 * resumed run continues exactly as an uninterrupted one. */
#ifndef HFC_NN_CKPT_H
#define HFC_NN_CKPT_H

#include <stddef.h>

#include "io/hfc_safetensors.h"
#include "nn/hfc_nn_optim.h"

/* Writes atomically. opt may be NULL (weights only, no hfc.* optimiser keys but hfc.step 0).
 * params are the model tensors (usually the optimiser's own list; the optimiser buffers take the
 * shapes of the optimiser's parameters). extra (n_extra pairs) is borrowed. */
int hfc_nn_ckpt_save(const char *path, const hfc_nn_optim_param *params, size_t n_params,
                     const hfc_nn_optim *opt, const hfc_st_meta *extra, size_t n_extra);

/* Reads path and copies every parameter (the shapes must match, HFC_EMISMATCH otherwise) and,
 * when opt is non-NULL, its buffers, step and hyper-parameters (the optimiser kind must match).
 * Everything is checked before anything is written, so on failure params and opt are untouched.
 * file_out (may be NULL) receives the parsed file, for the caller's metadata: caller frees with
 * hfc_safetensors_free. Tensors in the file that nobody asked for are ignored. */
int hfc_nn_ckpt_load(const char *path, const hfc_nn_optim_param *params, size_t n_params,
                     hfc_nn_optim *opt, hfc_safetensors_file **file_out);

typedef struct hfc_nn_net hfc_nn_net; /* nn/hfc_nn_net.h */
/* The same for a whole network: every parameter and buffer of the net (F32; int64 buffers such
 * as num_batches_tracked as I64, 0-dim ones as scalars), under its state_dict name, plus opt's
 * state (opt made from hfc_nn_optim_params_from_net, or NULL). Loading checks everything first
 * and leaves net and opt untouched on failure. */
int hfc_nn_ckpt_save_net(const char *path, hfc_nn_net *net, const hfc_nn_optim *opt,
                         const hfc_st_meta *extra, size_t n_extra);
int hfc_nn_ckpt_load_net(const char *path, hfc_nn_net *net, hfc_nn_optim *opt,
                         hfc_safetensors_file **file_out);

#endif
