/* libFuzzer target for residuals.csv (calib/hfc_calib_report.h, hfc_calib_residuals_parse).
 * Every accepted row has a non-empty NUL-terminated camera name without ',' or line breaks (the writer's rule), a
 * frame and corner id in range and finite numbers. */
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "calib/hfc_calib_report.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);
int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
  hfc_calib_residual *r;
  size_t n;
  if (hfc_calib_residuals_parse(data, size, "residuals.csv", &r, &n) < 0) return 0;
  for (size_t i = 0; i < n; i++) {
    size_t len = strnlen(r[i].camera, HFC_CALIB_NAME_MAX);
    if (len == 0 || len == HFC_CALIB_NAME_MAX || strpbrk(r[i].camera, ",\n\r")) abort();
    if (r[i].frame < 0 || r[i].corner_id < 0) abort();
    if (!isfinite(r[i].u_obs) || !isfinite(r[i].v_obs) || !isfinite(r[i].u_proj) ||
        !isfinite(r[i].v_proj))
      abort();
  }
  free(r);
  return 0;
}
