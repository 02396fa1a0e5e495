/* Builders of the standard architectures, as config text (so a user can save, edit and reload
 * the architecture: hfc_nn_net_parse) or directly as a network.
 *
 * ResNet (He et al. 2016, torchvision's layout and state_dict names: conv1, bn1, layer1.0.conv1,
 * ..., layerN.M.downsample.0/1, fc): depth 18 and 34 use basic blocks, 50 bottleneck blocks
 * (stride on the 3x3 conv, torchvision's "ResNet v1.5"). width = channels of the stem and of
 * layer1 (64 in the paper; 16 or 32 for a CPU demo), doubling per stage; in_channels input
 * planes; n_outputs features of the final linear layer fc (0: no fc, the network ends at the
 * global pool, {n, 8 width (x4 for 50)}).
 *
 * U-Net (METHOD.md section 3, DisplaceNet's encoder/decoder): depth 2x2 max-pool stages; each
 * level is two (3x3 conv without bias, norm, ReLU); the decoder upsamples x2 (bilinear), concats
 * the encoder level's output and applies two more; a final 1x1 conv (with bias) gives
 * out_channels maps at the input resolution. Level l has base * 2^l channels. Names: encL.conv1,
 * encL.bn1 (gn: encL.gn1), ..., decL.*, head. input_h and input_w must be multiples of 2^depth. */
#ifndef HFC_NN_BUILD_H
#define HFC_NN_BUILD_H

#include "nn/hfc_nn_net.h"

typedef struct hfc_nn_resnet_opts {
  int depth;       /* 18, 34 or 50 */
  int width;       /* stem channels, 64 for torchvision's */
  int in_channels; /* 3 for RGB */
  int n_outputs;   /* fc outputs (1000 for ImageNet); 0: no fc */
  int input_h, input_w;
} hfc_nn_resnet_opts;

typedef struct hfc_nn_unet_opts {
  int depth;        /* number of 2x down-samplings, >= 1 (4 in METHOD.md) */
  int base;         /* channels of level 0 (32) */
  int in_channels;  /* 3 */
  int out_channels; /* feature maps of the output (32 in METHOD.md) */
  int input_h, input_w;
  int group_norm; /* 0: batch norm; > 0: group norm with this many groups */
} hfc_nn_unet_opts;

/* torchvision's resnet18 for 224x224 RGB and 1000 classes. */
hfc_nn_resnet_opts hfc_nn_resnet_defaults(int depth);
/* METHOD.md's U-Net: 256x256 RGB -> 32 maps, depth 4, base 32, batch norm. */
hfc_nn_unet_opts hfc_nn_unet_defaults(void);

/* The config text; *text owned by the caller (free()). HFC_EINVAL naming the bad option. */
int hfc_nn_resnet_config(const hfc_nn_resnet_opts *o, char **text);
int hfc_nn_unet_config(const hfc_nn_unet_opts *o, char **text);
/* The network itself (config + parse); *out owned by the caller: hfc_nn_net_free. */
int hfc_nn_resnet_build(const hfc_nn_resnet_opts *o, hfc_nn_net **out);
int hfc_nn_unet_build(const hfc_nn_unet_opts *o, hfc_nn_net **out);

#endif
