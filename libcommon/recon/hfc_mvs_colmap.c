/* PLACEHOLDER until the COLMAP dense engine lands (this session). */
#include "recon/hfc_mvs_colmap.h"

#include "core/hfc_error.h"

int hfc_mvs_colmap_has_cuda(void) { return 0; }

int hfc_mvs_colmap_run(const hfc_studio *s, int64_t frame, const char *masks_subdir,
                       const char *work_dir, const char *out_ply) {
  (void)s, (void)frame, (void)masks_subdir, (void)work_dir, (void)out_ply;
  return hfc_error_set(HFC_EUNSUPPORTED, "the colmap engine is not built yet; use --engine cpu");
}
