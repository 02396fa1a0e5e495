/* Camera-set conversion between COLMAP models (text/binary), EasyMocap intri.yml + extri.yml
 * folders and nerfstudio transforms.json: the one implementation behind `hfc-camconv` and
 * `hfc-calib convert`, which keep only their option tables, input detection and messages.
 * COLMAP <-> YAML goes through io/hfc_camyaml.h (the pixel-shift rule lives there),
 * transforms.json through io/hfc_nerfstudio.h; YAML <-> JSON passes through a COLMAP model in
 * memory. */
#ifndef HFC_CAMCONVERT_H
#define HFC_CAMCONVERT_H

#include <stddef.h>

#include "io/hfc_camyaml.h"
#include "io/hfc_colmap.h"

typedef enum hfc_camfmt {
  HFC_CAMFMT_COLMAP = 1, /* a folder with cameras, images, points3D (.txt or .bin) */
  HFC_CAMFMT_YAML = 2,   /* a folder with intri.yml, extri.yml */
  HFC_CAMFMT_NERF = 3    /* transforms.json (the file, or a folder holding it) */
} hfc_camfmt;

/* The --camera-model choice list; hfc_camconvert_model_of_choice maps its index to a COLMAP
 * camera model id (0 "auto" -> -1: the smallest exact model). */
#define HFC_CAMCONVERT_MODEL_CHOICES \
  "auto|SIMPLE_PINHOLE|PINHOLE|SIMPLE_RADIAL|RADIAL|OPENCV|FULL_OPENCV"
int hfc_camconvert_model_of_choice(int choice);

/* Parses --image-size "WxH" (both >= 1) into *w, *h; else HFC_EINVAL naming --image-size. */
int hfc_camconvert_parse_size(const char *s, int *w, int *h);

/* 1 when P is an existing folder. */
int hfc_camconvert_is_dir(const char *p);

/* The transforms.json path of P into buf: P itself when it ends in .json, else
 * P/transforms.json. */
int hfc_camconvert_json_path(const char *p, char *buf, size_t cap);

typedef struct hfc_camconvert_opts {
  hfc_camyaml_conv_opts conv;  /* COLMAP <-> YAML rules; conv.label names IN in messages */
  hfc_colmap_type colmap_type; /* COLMAP output files (HFC_COLMAP_TEXT or HFC_COLMAP_BINARY) */
  const char *image_prefix;    /* transforms.json file_path = prefix + image name; borrowed */
} hfc_camconvert_opts;

/* What hfc_camconvert_run wrote, for the caller's summary line. */
typedef struct hfc_camconvert_result {
  char path[4096];  /* OUT, or the transforms.json file written */
  size_t n_cameras; /* COLMAP cameras or YAML cameras written */
  size_t n_images;  /* COLMAP images or transforms.json frames written (0 for YAML) */
  size_t n_points3d;
  int stale_binary; /* 1: text written into a folder that also holds a binary model, which
                       COLMAP reads in preference */
} hfc_camconvert_result;

/* Reads IN as FROM, converts it to TO and writes OUT (a folder for COLMAP and YAML, created when
 * missing; a .json file or a folder for transforms.json). Everything is read, converted and
 * checked before OUT is created, so a bad input leaves nothing behind. res may be NULL. */
int hfc_camconvert_run(const char *in, hfc_camfmt from, const char *out, hfc_camfmt to,
                       const hfc_camconvert_opts *o, hfc_camconvert_result *res);

#endif
