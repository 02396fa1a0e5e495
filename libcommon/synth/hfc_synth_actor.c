/* The actor of the synthetic studio. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/hfc_alloc.h"
#include "core/hfc_error.h"
#include "core/hfc_path.h"
#include "synth/hfc_synth_internal.h"

struct hfc__actor {
  double centre[3];
};

int hfc__actor_create(const hfc_synth_opts *o, hfc__actor **out) {
  char clip[4096];
  *out = NULL;
  HFC_RETURN_ERROR_IF(!o->data_dir || !*o->data_dir, HFC_EINVAL,
                      "no data folder: give --data DIR (the shared assets with makehuman/)");
  if (o->clip) {
    HFC_RETURN_ERROR_IF(strlen(o->clip) >= sizeof clip, HFC_ERANGE, "--clip: path too long");
    strcpy(clip, o->clip);
  } else {
    int n = snprintf(clip, sizeof clip, "%s/cmu_mocap/%s", o->data_dir, HFC_SYNTH_DEFAULT_CLIP);
    HFC_RETURN_ERROR_IF(n < 0 || (size_t)n >= sizeof clip, HFC_ERANGE, "--data: path too long");
  }
  HFC_RETURN_ERROR_IF(!hfc_path_exists(clip), HFC_ENOENT, "%s: no such file", clip);
  HFC_NEW_ZEROED(*out, 1);
  if (!*out) return HFC_ENOMEM;
  (*out)->centre[1] = 0.95;
  return HFC_OK;
}

void hfc__actor_free(hfc__actor *a) { free(a); }

void hfc__actor_centre(const hfc__actor *a, double target[3]) {
  memcpy(target, a->centre, 3 * sizeof(double));
}

typedef struct seq_job {
  hfc__actor *a;
  const hfc_synth_opts *o;
  const hfc_synth_camera *cams;
  const hfc__backdrop *backdrops;
  const char *dir;
  int scan;
} seq_job;

static int render_item(void *ctx, int item) {
  const seq_job *J = ctx;
  const hfc_synth_opts *o = J->o;
  int f = item / o->n_cameras, k = item % o->n_cameras;
  int rc = HFC_OK;
  hfc_image *img = NULL;
  char path[4200];
  HFC_CHECK_GOTO(rc, hfc__backdrop_render(&J->backdrops[k], NULL, &img), out);
  HFC_CHECK_GOTO(rc, hfc__defects_apply(img, o->blur, o->noise,
                                        hfc__hash(o->seed, HFC__TAG_ACTOR, (uint64_t)J->scan, 0), k, f),
                 out);
  HFC_CHECK_GOTO(rc, hfc__cam_frame_path(path, sizeof path, J->dir, "images", k, f, ".png"), out);
  HFC_CHECK_GOTO(rc, hfc_path_mkdirs_for(path), out);
  HFC_CHECK_GOTO(rc, hfc__write_rgb(path, img, o->jpeg_quality), out);
out:
  hfc_image_free(img);
  return rc;
}

int hfc__actor_sequence(hfc__actor *a, const hfc_synth_opts *o, const hfc_synth_camera *cams,
                        const hfc__backdrop *backdrops, const char *dir, int scan) {
  seq_job J = {a, o, cams, backdrops, dir, scan};
  int n = scan ? o->n_scan_frames : o->n_frames;
  return hfc__parallel_items(n * o->n_cameras, render_item, &J);
}
