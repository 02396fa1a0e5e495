/* Per-frame character parameters as JSON (hfc_params_io.h). */
#include "character/hfc_params_io.h"

#include <cjson/cJSON.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "core/hfc_alloc.h"
#include "core/hfc_error.h"
#include "core/hfc_file.h"

/* Reads member key of obj as exactly n finite numbers into dst. A missing member is an error
 * unless optional (dst then stays zero). */
static int read_array(const cJSON *obj, const char *key, size_t n, int optional, double *dst,
                      const char *label) {
  const cJSON *a = cJSON_GetObjectItemCaseSensitive(obj, key);
  if (!a) {
    HFC_RETURN_ERROR_IF(!optional, HFC_EFORMAT, "%s: no \"%s\" array", label, key);
    return HFC_OK;
  }
  HFC_RETURN_ERROR_IF(!cJSON_IsArray(a), HFC_EFORMAT, "%s: \"%s\" is not an array", label, key);
  size_t len = (size_t)cJSON_GetArraySize(a);
  HFC_RETURN_ERROR_IF(len != n, HFC_EMISMATCH, "%s: \"%s\" has %zu values, the character needs %zu",
                      label, key, len, n);
  size_t i = 0;
  for (const cJSON *e = a->child; e; e = e->next, i++) {
    HFC_RETURN_ERROR_IF(!cJSON_IsNumber(e), HFC_EFORMAT, "%s: \"%s\"[%zu] is not a number", label,
                        key, i);
    HFC_RETURN_ERROR_IF(!isfinite(e->valuedouble), HFC_ERANGE, "%s: \"%s\"[%zu] is not finite",
                        label, key, i);
    dst[i] = e->valuedouble;
  }
  return HFC_OK;
}

void hfc_params_frame_clear(hfc_params_frame *p) {
  if (!p) return;
  free(p->theta);
  free(p->beta);
  memset(p, 0, sizeof *p);
}

int hfc_params_parse(const char *text, size_t n, const char *label, size_t n_dofs,
                     size_t n_blendshapes, hfc_params_frame *out) {
  memset(out, 0, sizeof *out);
  int rc = HFC_OK;
  cJSON *root = cJSON_ParseWithLength(text, n);
  if (!root) return hfc_error_set(HFC_EFORMAT, "%s: not valid JSON", label);
  if (!cJSON_IsObject(root)) HFC_FAIL_GOTO(rc, fail, HFC_EFORMAT, "%s: not a JSON object", label);
  out->n_dofs = n_dofs;
  out->n_blendshapes = n_blendshapes;
  HFC_NEW_ZEROED(out->theta, n_dofs);
  HFC_NEW_ZEROED(out->beta, n_blendshapes);
  if (!out->theta || !out->beta) {
    rc = HFC_ENOMEM;
    goto fail;
  }
  HFC_CHECK_GOTO(rc, read_array(root, "theta", n_dofs, 0, out->theta, label), fail);
  HFC_CHECK_GOTO(rc, read_array(root, "alpha", 3, 0, out->alpha, label), fail);
  HFC_CHECK_GOTO(rc, read_array(root, "t", 3, 0, out->t, label), fail);
  HFC_CHECK_GOTO(rc, read_array(root, "beta", n_blendshapes, 1, out->beta, label), fail);
  cJSON_Delete(root);
  return HFC_OK;
fail:
  cJSON_Delete(root);
  hfc_params_frame_clear(out);
  return rc;
}

int hfc_params_read(const char *path, size_t n_dofs, size_t n_blendshapes, hfc_params_frame *out) {
  memset(out, 0, sizeof *out);
  uint8_t *buf = NULL;
  size_t n = 0;
  HFC_FORWARD_IF_ERROR(hfc_file_read_all(path, (size_t)1 << 28, &buf, &n));
  int rc = hfc_params_parse((const char *)buf, n, path, n_dofs, n_blendshapes, out);
  free(buf);
  return rc;
}

hfc_character_params hfc_params_frame_view(const hfc_params_frame *p) {
  hfc_character_params v = {0};
  v.theta = p->theta;
  v.alpha = p->alpha;
  v.t = p->t;
  v.beta = p->n_blendshapes ? p->beta : NULL;
  return v;
}
