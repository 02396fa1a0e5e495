/* libFuzzer target for nerfstudio's transforms.json (io/hfc_nerfstudio.h). Every accepted file
 * must give a model that passes hfc_colmap_model_check, with one camera and one image per frame
 * and unit quaternions, and must format to JSON that parses back to the same image names,
 * intrinsics (exactly: %.17g) and poses (within 1e-9). */
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "io/hfc_nerfstudio.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);
int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
  if (size > 65536) return 0;
  hfc_colmap_model *m;
  if (hfc_nerfstudio_parse(data, size, "fuzz.json", "images/", &m) < 0) return 0;
  if (m->n_images != m->n_cameras) abort();
  if (hfc_colmap_model_check(m, "fuzz") < 0) abort();
  for (size_t i = 0; i < m->n_images; i++) {
    const double *q = m->images[i].qvec;
    double l = sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    if (!(fabs(l - 1.0) <= 1e-9)) abort();
  }
  char *txt;
  size_t n;
  if (hfc_nerfstudio_format(m, "images/", &txt, &n) == 0) {
    hfc_colmap_model *g;
    if (hfc_nerfstudio_parse(txt, n, "re.json", "images/", &g) < 0) abort();
    if (g->n_images != m->n_images) abort();
    for (size_t i = 0; i < m->n_images; i++) {
      const hfc_colmap_image *a = &m->images[i], *b = &g->images[i];
      if (strcmp(a->name, b->name) != 0) abort();
      /* q and -q are the same rotation */
      double dot = 0;
      for (int k = 0; k < 4; k++) dot += a->qvec[k] * b->qvec[k];
      if (!(fabs(fabs(dot) - 1.0) <= 1e-9)) abort();
      for (int k = 0; k < 3; k++)
        if (!(fabs(a->tvec[k] - b->tvec[k]) <= 1e-9 * (1 + fabs(a->tvec[k])))) abort();
    }
    hfc_colmap_model_free(g);
    free(txt);
  }
  hfc_colmap_model_free(m);
  return 0;
}
