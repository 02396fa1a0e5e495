/* libFuzzer target for the EasyMocap camera files (intri.yml / extri.yml through the OpenCV
 * FileStorage shim). The input is intri.yml, optionally followed by a NUL byte and extri.yml.
 * Every accepted set must pass hfc_camyaml_check, and must serialize to documents that parse
 * back to the same names, image sizes, exactly equal intrinsics (OpenCV writes %.16e) and poses
 * (within 1e-9: R_ is re-derived from the matrix on writing). */
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "io/hfc_camyaml.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);
int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
  if (size > 16384) return 0; /* OpenCV's YAML parser is not what is under test; keep runs short */
  const char *txt = (const char *)data;
  const uint8_t *nul = memchr(data, 0, size);
  size_t ni = nul ? (size_t)(nul - data) : size;
  const char *ex = nul ? txt + ni + 1 : NULL;
  size_t ne = nul ? size - ni - 1 : 0;
  hfc_camyaml_set *s;
  if (hfc_camyaml_parse(txt, ni, "intri.yml", ex, ne, "extri.yml", &s) < 0) return 0;
  if (s->n_cameras == 0) abort();
  if (hfc_camyaml_check(s, "fuzz") < 0) abort();
  char *bi, *be;
  size_t nbi, nbe;
  if (hfc_camyaml_serialize(s, &bi, &nbi, &be, &nbe) < 0) abort();
  hfc_camyaml_set *g;
  if (hfc_camyaml_parse(bi, nbi, "a", be, be ? nbe : 0, "b", &g) < 0) abort();
  if (g->n_cameras != s->n_cameras) abort();
  for (size_t i = 0; i < s->n_cameras; i++) {
    const hfc_camyaml_camera *a = &s->cameras[i], *b = &g->cameras[i];
    if (strcmp(a->name, b->name) != 0 || a->width != b->width || a->height != b->height) abort();
    /* == rather than memcmp: a -0 coefficient may come back as +0 */
    if (a->K.fx != b->K.fx || a->K.fy != b->K.fy || a->K.cx != b->K.cx || a->K.cy != b->K.cy)
      abort();
    for (int k = 0; k < 5; k++)
      if (a->K.dist[k] != b->K.dist[k]) abort();
    if (a->has_pose != b->has_pose) abort();
    if (a->has_pose)
      for (int k = 0; k < 9; k++)
        if (!(fabs(a->R[k] - b->R[k]) <= 1e-9) || (k < 3 && a->t[k] != b->t[k])) abort();
  }
  free(bi);
  free(be);
  hfc_camyaml_free(g);
  hfc_camyaml_free(s);
  return 0;
}
