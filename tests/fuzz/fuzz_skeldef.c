/* libFuzzer target for the skeleton definition JSON (rig/hfc_skeldef.h) and the joints file
 * (rig/hfc_skelfit.h): the first byte picks the parser (even: skeleton, odd: joints). An accepted
 * skeleton must have one root first, parents before children, unique names, unit DOF axes with
 * lo <= hi, and must survive encode -> parse unchanged in structure; when every joint has a head
 * it must convert to a valid hfc_skeleton. An accepted joints file has finite positions and
 * confidences in [0, 1]. */
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "rig/hfc_skeldef.h"
#include "rig/hfc_skelfit.h"

static void check_skeleton(const hfc_skeldef *d) {
  if (d->n_joints < 1 || d->joints[0].parent != -1) abort();
  for (size_t j = 0; j < d->n_joints; j++) {
    const hfc_skeldef_joint *J = &d->joints[j];
    if (j && (J->parent < 0 || (size_t)J->parent >= j)) abort();
    for (size_t i = 0; i < j; i++)
      if (!strcmp(d->joints[i].name, J->name)) abort();
    for (uint32_t k = 0; k < J->n_dofs; k++) {
      const hfc_dof *f = &J->dofs[k];
      double l = sqrt(f->axis[0] * f->axis[0] + f->axis[1] * f->axis[1] + f->axis[2] * f->axis[2]);
      if (fabs(l - 1.0) > 1e-9 || !(f->lo <= f->hi)) abort();
    }
  }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);
int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
  if (size < 1) return 0;
  const uint8_t *buf = data + 1;
  size_t n = size - 1;
  if (data[0] & 1) {
    hfc_joint_positions *p;
    if (hfc_joint_positions_parse(buf, n, "fuzz.json", &p) < 0) return 0;
    for (size_t k = 0; k < p->n; k++) {
      for (int a = 0; a < 3; a++)
        if (!isfinite(p->positions[3 * k + a])) abort();
      if (!(p->confidence[k] >= 0 && p->confidence[k] <= 1)) abort();
    }
    hfc_joint_positions_free(p);
    return 0;
  }
  hfc_skeldef *d;
  if (hfc_skeldef_parse(buf, n, "fuzz.json", &d) < 0) return 0;
  check_skeleton(d);
  char *json;
  if (hfc_skeldef_encode(d, &json) == 0) {
    hfc_skeldef *e;
    if (hfc_skeldef_parse(json, strlen(json), "re.json", &e) < 0) abort();
    if (e->n_joints != d->n_joints) abort();
    for (size_t j = 0; j < d->n_joints; j++)
      if (strcmp(e->joints[j].name, d->joints[j].name) || e->joints[j].parent != d->joints[j].parent ||
          e->joints[j].n_dofs != d->joints[j].n_dofs || e->joints[j].has_head != d->joints[j].has_head)
        abort();
    hfc_skeldef_free(e);
    free(json);
  }
  hfc_skeleton s;
  double *tails;
  if (hfc_skeldef_to_skeleton(d, "fuzz", &s, &tails) == 0) {
    if (hfc_skeleton_validate(&s, "fuzz") < 0) abort();
    hfc_skeleton_clear(&s);
    free(tails);
  }
  hfc_skeldef_free(d);
  return 0;
}
