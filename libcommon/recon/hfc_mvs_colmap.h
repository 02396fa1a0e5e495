/* hfc-mvs --engine colmap: COLMAP's dense path (image_undistorter, patch_match_stereo,
 * stereo_fusion) run with the studio's known poses, through COLMAP's command line with argument
 * vectors. COLMAP's patch_match_stereo needs CUDA; Debian's COLMAP is built without it. */
#ifndef HFC_MVS_COLMAP_H
#define HFC_MVS_COLMAP_H

#include <stdint.h>

#include "io/hfc_studio.h"

/* 1 when the colmap program on PATH (or $HFC_COLMAP) reports CUDA, 0 when it reports none,
 * negative (message recorded) when it cannot be run. */
int hfc_mvs_colmap_has_cuda(void);

/* Dense cloud of one frame into out_ply (atomically), working in work_dir (created; kept for
 * inspection). Without CUDA: HFC_EUNSUPPORTED with the message "colmap <version> was built
 * without CUDA, so patch_match_stereo cannot run; use --engine cpu". */
int hfc_mvs_colmap_run(const hfc_studio *s, int64_t frame, const char *masks_subdir,
                       const char *work_dir, const char *out_ply);

#endif
